// Interop test of `obms-store export --format mcap` with the published MCAP
// reader, @mcap/core: a session recorded by a real obms (simulator, corridor)
// is exported as MCAP and as CSV; the MCAP file must open with its summary
// and chunk indexes, pass every CRC, hold per channel as many messages as the
// session has samples (events: as many log messages), carry the bridge's
// channels and schemas, and its values must equal the database's (via the
// CSV export). The session is recorded with the simulated camera, whose
// frames the store keeps ([camera] record_rate_hz, default 2): every stored
// frame must come out on /obms/camera as a foxglove.CompressedImage whose
// base64 data is the stored JPEG byte for byte, with a calibration beside
// it. The battery the store keeps per sample (schema 6; the simulator has
// one) must come out on /obms/battery, one obms.BatteryState per sample with
// battery_present 1, equal to the CSV export's battery columns. A truncated
// and a damaged copy must be detected. Then a second obms on
// the same file replays the session (PROTOCOL.md section 11.2): a Foxglove
// client on /obms/camera must receive the stored frames, byte for byte.
// Usage: node mcap_test.js OBMS OBMS_STORE REPO_ROOT
"use strict";

const { spawn, execFileSync } = require("child_process");
const interop = require("../support/interop");
const { check, fail, finish, sleep } = interop;
const fs = require("fs");
const os = require("os");
const path = require("path");
let McapIndexedReader, McapStreamReader, Zstd;
try {
  ({ McapIndexedReader, McapStreamReader } = require("@mcap/core"));
  Zstd = require("@foxglove/wasm-zstd");  // the chunks are zstd-compressed (the default)
} catch (e) {
  console.error(`FAIL the npm packages are missing (${e.message}): run \`npm ci\` in tests/foxglove (scripts/test does)`);
  process.exit(1);
}

const [obmsBin, storeBin, root] = process.argv.slice(2);
function bufferReadable(buf) {
  return {
    size: async () => BigInt(buf.length),
    read: async (offset, length) => {
      const o = Number(offset), n = Number(length);
      if (o + n > buf.length) throw new Error(`read past the end (${o}+${n} > ${buf.length})`);
      return new Uint8Array(buf.buffer, buf.byteOffset + o, n);
    },
  };
}

async function record(dir) {
  const db = path.join(dir, "obms.db");
  const proc = spawn(obmsBin, ["--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"), "--listen", "127.0.0.1:0",
                               "--db", db, "--model-dir", path.join(dir, "models"), "--clock", "real", "--camera", "sim"]);
  let log = "";
  proc.stderr.on("data", (d) => (log += d));
  proc.stdout.on("data", (d) => (log += d));
  await sleep(2500);
  proc.kill("SIGTERM");
  const code = await new Promise((r) => proc.on("exit", r));
  if (code !== 0) throw new Error(`obms exited ${code}:\n${log}`);
  return db;
}

function csvRows(text) {
  const [head, ...lines] = text.trim().split("\n");
  const cols = head.split(",");
  return lines.map((l) => Object.fromEntries(l.split(",").map((v, i) => [cols[i], v])));
}

// A replay of session 1 through a real obms: the Foxglove client watching
// /obms/camera receives the recorded JPEGs (stored: [t_ns, w, h, HEX]).
async function replayFrames(db, stored) {
  const { FoxgloveClient } = require("@foxglove/ws-protocol");
  const WebSocket = require("ws");
  const proc = await interop.startObms(obmsBin, ["--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"),
    "--listen", "127.0.0.1:0", "--foxglove", "127.0.0.1:0", "--db", db, "--clock", "real", "--camera", "sim",
    "--log-level", "info"], { foxglove: true });
  try {
    const ws = new WebSocket(`ws://127.0.0.1:${proc.fox}`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
    const client = new FoxgloveClient({ ws });
    const images = [];
    let replaying = false, duringReplay = 0;
    await new Promise((resolve) => client.on("advertise", (channels) => {
      const cam = channels.find((c) => c.topic === "/obms/camera");
      if (cam) client.subscribe(cam.id);
      resolve();
    }));
    client.on("message", ({ data }) => {
      images.push(Buffer.from(JSON.parse(new TextDecoder().decode(data)).data, "base64").toString("hex").toUpperCase());
      if (replaying) duringReplay += 1;
    });
    client.on("error", () => {});
    let ended = null;
    const ctl = interop.obmsConnection(proc.tcp, (m) => {
      if (m.type === "welcome") ctl.write(JSON.stringify({ type: "replay", id: 2, session: 1, rate: 1 }) + "\n");
      if (m.type === "reply" && m.id === 2 && m.ok !== false) replaying = true;
      if (m.type === "event" && m.event === "replay_end") { ended = m; replaying = false; }
    });
    ctl.on("error", () => {});
    ctl.write(JSON.stringify({ type: "hello", version: 1, role: "control", name: "replay-frames" }) + "\n");
    const keep = setInterval(() => ctl.write(JSON.stringify({ type: "ping", id: 9 }) + "\n"), 500);
    await interop.until(() => ended !== null, 20000);
    clearInterval(keep);
    await sleep(300);
    check(ended && ended.reason === "finished", `the replay of session 1 finished (${JSON.stringify(ended)})`);
    const shown = stored.filter((f) => images.includes(f[3])).length;
    // The last frame may have been captured after the last sample (the replay ends there).
    check(shown >= Math.max(1, stored.length - 1),
          `a replay shows the recorded frames to /obms/camera watchers (${shown} of ${stored.length} stored frames among ${images.length} images)`);
    // The live camera (10 Hz, the same start pose: the same pictures) is held
    // back meanwhile: only the recorded frames, each once (one live frame
    // already on its way when the replay began may still arrive).
    check(duringReplay >= Math.max(1, stored.length - 1) && duringReplay <= stored.length + 1,
          `during the replay only the recorded frames reach the watcher (${duringReplay} images, ${stored.length} stored)`);
    ws.close();
    ctl.destroy();
  } finally {
    proc.kill("SIGTERM");
    await new Promise((r) => (proc.exited !== undefined ? r() : proc.on("exit", r)));
  }
}

async function main() {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "obms-mcap-"));
  try {
    const db = await record(dir);
    const file = path.join(dir, "s1.mcap");
    execFileSync(storeBin, ["export", "1", "--db", db, "--format", "mcap", "--chunk-bytes", "32768", "-o", file], { stdio: "pipe" });
    const csv = csvRows(execFileSync(storeBin, ["export", "1", "--db", db, "-o", "-"], { stdio: ["ignore", "pipe", "pipe"] }).toString());
    check(csv.length >= 20, `the session has ${csv.length} samples`);
    check(!fs.existsSync(file + ".part"), "no .part file is left");
    const bytes = fs.readFileSync(file);

    await Zstd.isLoaded;
    const decompressHandlers = { zstd: (data, size) => Zstd.decompress(data, Number(size)) };
    const reader = await McapIndexedReader.Initialize({ readable: bufferReadable(bytes), decompressHandlers });
    check(reader.chunkIndexes.every((c) => c.compression === "zstd" && c.compressedSize < c.uncompressedSize),
          "chunks are zstd-compressed by default");
    check(reader.chunkIndexes.length >= 4, `chunk indexes in the summary (${reader.chunkIndexes.length} chunks of 32 KiB)`);
    check(reader.statistics != null, "statistics in the summary");
    const topics = new Map([...reader.channelsById.values()].map((c) => [c.topic, c]));
    const names = {
      "/obms/telemetry": "obms.Telemetry", "/obms/sonar": "obms.SonarRanges", "/obms/pose": "foxglove.PoseInFrame",
      "/obms/truth": "foxglove.PoseInFrame", "/tf": "foxglove.FrameTransforms", "/obms/scene": "foxglove.SceneUpdate",
      "/obms/log": "foxglove.Log", "/obms/learner": "obms.Learner",
    };
    for (const [topic, schemaName] of Object.entries(names)) {
      const c = topics.get(topic);
      const s = c && reader.schemasById.get(c.schemaId);
      check(c && c.messageEncoding === "json" && s && s.name === schemaName && s.encoding === "jsonschema",
            `${topic}: json, schema ${schemaName} (jsonschema)`);
    }
    const byTopic = new Map();
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      const topic = reader.channelsById.get(m.channelId).topic;
      if (!byTopic.has(topic)) byTopic.set(topic, []);
      byTopic.get(topic).push({ logTime: m.logTime, json: JSON.parse(new TextDecoder().decode(m.data)) });
    }
    for (const topic of ["/obms/telemetry", "/obms/sonar", "/obms/pose", "/tf", "/obms/scene", "/obms/learner", "/obms/truth"]) {
      const n = (byTopic.get(topic) || []).length;
      check(n === csv.length, `${topic}: ${n} messages, one per sample (${csv.length})`);
      const stat = reader.statistics.channelMessageCounts.get(topics.get(topic).id);
      check(Number(stat) === n, `${topic}: statistics count ${stat} equals the messages read`);
    }
    const events = Number(execFileSync("sqlite3", [db, "SELECT count(*) FROM events WHERE session_id = 1"]).toString());
    check((byTopic.get("/obms/log") || []).length === events, `/obms/log: ${events} events of the session`);

    // Values equal the database's, tick by tick (CSV export of the same session).
    const tele = new Map(byTopic.get("/obms/telemetry").map((m) => [m.json.tick, m]));
    const first = byTopic.get("/obms/telemetry")[0];
    const offset = first.logTime - BigInt(Math.round(first.json.t * 1e9));
    check(Math.abs(Number(BigInt(Date.now()) * 1000000n - offset) / 1e9) < 3600,
          "log times are Unix time (the session's start), not control-clock time");
    let compared = 0, bad = 0;
    for (const row of csv) {
      const m = tele.get(Number(row.tick));
      if (!m) { bad += 1; continue; }
      compared += 1;
      for (let i = 0; i < 7; i += 1) if (Math.abs(m.json.sonar_m[i] - Number(row[`sonar_${i} [m]`])) > 1e-12) bad += 1;
      if (Math.abs(m.json.t - Number(row["t_s [s]"])) > 1e-9) bad += 1;
      if (m.json.mode !== row.mode) bad += 1;
      if (Math.abs(m.json.truth.x - Number(row["truth_x [m]"])) > 1e-9) bad += 1;
      // Log times are Unix time: one offset from the control clock for all.
      // (the CSV's t_s may be rounded: a few ns)
      const d = m.logTime - BigInt(Math.round(Number(row["t_s [s]"]) * 1e9)) - offset;
      if (d > 10n || d < -10n) bad += 1;
    }
    check(compared === csv.length && bad === 0, `telemetry equals the database for every tick (${compared} ticks, ${bad} differences)`);
    const sonar = byTopic.get("/obms/sonar");
    check(sonar.every((m, i) => JSON.stringify(m.json.ranges_m) === JSON.stringify(byTopic.get("/obms/telemetry")[i].json.sonar_m)),
          "/obms/sonar equals telemetry's sonar_m");
    const world = byTopic.get("/obms/scene").filter((m) => m.json.entities.some((e) => e.id === "world"));
    check(world.length >= 1, `the scene carries the world (${world.length} times)`);

    // Camera frames (schema 6): one CompressedImage per stored frame, the same bytes.
    const stored = execFileSync("sqlite3", [db, "SELECT capture_t_ns || ' ' || width || ' ' || height || ' ' || hex(data) FROM camera_frames WHERE session_id = 1 ORDER BY capture_t_ns"])
      .toString().trim().split("\n").filter((l) => l.length > 0).map((l) => l.split(" "));
    check(stored.length >= 2, `the session recorded camera frames (${stored.length})`);
    for (const [topic, schemaName] of [["/obms/camera", "foxglove.CompressedImage"], ["/obms/camera_calibration", "foxglove.CameraCalibration"]]) {
      const c = topics.get(topic);
      const s = c && reader.schemasById.get(c.schemaId);
      check(c && c.messageEncoding === "json" && s && s.name === schemaName, `${topic}: json, schema ${schemaName}`);
    }
    const images = byTopic.get("/obms/camera") || [];
    const calibrations = byTopic.get("/obms/camera_calibration") || [];
    check(images.length === stored.length && calibrations.length === stored.length,
          `/obms/camera: ${images.length} images and ${calibrations.length} calibrations for ${stored.length} stored frames`);
    let sameBytes = 0;
    images.forEach((m, i) => {
      const jpeg = Buffer.from(m.json.data, "base64");
      if (i < stored.length && m.json.format === "jpeg" && m.json.frame_id === "camera" && jpeg[0] === 0xff && jpeg[1] === 0xd8 &&
          jpeg.toString("hex").toUpperCase() === stored[i][3] && Math.abs(Number(m.logTime - offset - BigInt(stored[i][0]))) <= 1000) sameBytes += 1;
    });
    check(sameBytes === stored.length, `every image is its stored JPEG at its capture time (${sameBytes} of ${stored.length})`);
    check(calibrations.every((m, i) => i < stored.length && m.json.width === Number(stored[i][1]) && m.json.height === Number(stored[i][2]) &&
                             m.json.K.length === 9 && m.json.K[0] > 0 && m.json.frame_id === "camera"),
          "each calibration has the frame's size and a pinhole K");

    // The battery (schema 6): one /obms/battery per sample with a battery,
    // its readings those of the CSV export's battery columns.
    {
      const c = topics.get("/obms/battery");
      const s = c && reader.schemasById.get(c.schemaId);
      check(c && c.messageEncoding === "json" && s && s.name === "obms.BatteryState", "/obms/battery: json, schema obms.BatteryState");
      const withBattery = csv.filter((row) => row.battery_present === "1");
      check(withBattery.length === csv.length, `the simulator's battery is in every sample (${withBattery.length} of ${csv.length})`);
      const battery = byTopic.get("/obms/battery") || [];
      check(battery.length === withBattery.length, `/obms/battery: ${battery.length} messages, one per sample with a battery (${withBattery.length})`);
      const near = (a, cell) => (cell === "" ? a === null : a !== null && Math.abs(a - Number(cell)) <= 1e-9 * Math.max(1, Math.abs(a)));
      let batteryBad = 0;
      battery.forEach((m, i) => {
        const row = withBattery[i], b = m.json;
        if (!row) { batteryBad += 1; return; }
        if (!near(b.voltage, row["battery_voltage [V]"]) || !near(b.current, row["battery_current [A]"])) batteryBad += 1;
        if (!near(b.percentage, row["battery_charge [1]"]) || !near(b.temperature, row["battery_temperature [degC]"])) batteryBad += 1;
        if (b.present !== true || !["ok", "warning", "critical", "fault"].includes(b.level)) batteryBad += 1;
        const ts = BigInt(b.timestamp.sec) * 1000000000n + BigInt(b.timestamp.nsec);
        if (ts !== m.logTime) batteryBad += 1;
        const d = m.logTime - offset - BigInt(Math.round(Number(row["t_s [s]"]) * 1e9));
        if (d > 10n || d < -10n) batteryBad += 1;
      });
      check(battery.length > 0 && batteryBad === 0,
            `every /obms/battery message equals its sample's battery columns (${battery.length} messages, ${batteryBad} differences)`);
      check(battery.length > 0 && battery[0].json.level === "ok" && battery[0].json.voltage > 20,
            `a full simulated pack reads ok (${battery.length ? JSON.stringify(battery[0].json) : "none"})`);
    }

    await replayFrames(db, stored);

    // A truncated file is detected: no footer/summary for the indexed reader,
    // an incomplete stream for the streaming reader.
    const cut = bytes.subarray(0, Math.floor(bytes.length * 0.6));
    let indexedRefused = false;
    try { await McapIndexedReader.Initialize({ readable: bufferReadable(cut), decompressHandlers }); } catch (e) { indexedRefused = true; }
    check(indexedRefused, "a truncated export is refused by the indexed reader");
    const stream = new McapStreamReader({ validateCrcs: true, decompressHandlers });
    stream.append(cut);
    let rec, sawFooter = false, streamError = false;
    try {
      while ((rec = stream.nextRecord()) !== undefined) if (rec.type === "Footer") sawFooter = true;
    } catch (e) { streamError = true; }
    check(!sawFooter && (streamError || !stream.done()), "and the streaming reader sees it end early");
    // A damaged byte inside a chunk fails its CRC.
    const damaged = Buffer.from(bytes);
    const chunk = reader.chunkIndexes[0];
    damaged[Number(chunk.chunkStartOffset) + Number(chunk.chunkLength) - 20] ^= 0xff;
    let crcCaught = false;
    try {
      const r2 = await McapIndexedReader.Initialize({ readable: bufferReadable(damaged), decompressHandlers });
      for await (const m of r2.readMessages({ validateCrcs: true })) void m;
    } catch (e) { crcCaught = /crc|zstd|decompress|corrupt|size/i.test(e.message); }
    check(crcCaught, "a damaged chunk fails its CRC or its decompression");

    // A session that does not exist: a clear error, no file.
    let err = "";
    try {
      execFileSync(storeBin, ["export", "99", "--db", db, "--format", "mcap", "-o", path.join(dir, "none.mcap")], { stdio: "pipe" });
    } catch (e) { err = e.stderr.toString(); }
    check(/99/.test(err) && !fs.existsSync(path.join(dir, "none.mcap")), `a missing session is an error naming it (${err.trim()})`);
  } catch (e) {
    fail(e.stack || e);
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
  finish();
}

main();
