// Interop test of obms's Foxglove WebSocket bridge (proto/FOXGLOVE.md) with
// the published client, @foxglove/ws-protocol over ws, and ajv for the JSON
// Schemas. Starts a real obms on the simulator (corridor world) with the
// bridge and its TCP server on ephemeral ports, then checks:
//   - serverInfo and the advertised channels (topics, schema names, schemas
//     that compile);
//   - every subscribed channel's messages validate against its schema, and
//     the values equal TCP telemetry of the same tick;
//   - events reach /obms/log;
//   - the simulated camera's frames on /obms/camera are JPEG images (SOI,
//     a baseline SOF0 of 320x240, EOI) stamped with a tick's time, and
//     /obms/camera_calibration has the renderer's pinhole;
//   - bad input (malformed JSON, unknown op, binary frames, unknown channel,
//     an oversize frame, no subprotocol) gets a status or a close, and a
//     client that stops reading disturbs no other client.
// Usage: node bridge_test.js OBMS_BINARY REPO_ROOT
"use strict";

const interop = require("../support/interop");

const { check, fail, finish, sleep } = interop;
const net = require("net");
const path = require("path");
let FoxgloveClient, WebSocket, Ajv;
try {
  ({ FoxgloveClient } = require("@foxglove/ws-protocol"));
  WebSocket = require("ws");
  Ajv = require("ajv");
} catch (e) {
  console.error(`FAIL the npm packages are missing (${e.message}): run \`npm ci\` in tests/foxglove (scripts/test does)`);
  process.exit(1);
}

const [obmsBin, root] = process.argv.slice(2);
if (!obmsBin || !root) {
  console.error("usage: node bridge_test.js OBMS_BINARY REPO_ROOT");
  process.exit(2);
}

function withTimeout(promise, ms, what) {
  return Promise.race([promise, new Promise((_, rej) => setTimeout(() => rej(new Error(`timeout: ${what}`)), ms))]);
}

// ---- obms ----
async function startObms() {
  const proc = await interop.startObms(obmsBin, [
    "--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"),
    "--listen", "127.0.0.1:0", "--foxglove", "127.0.0.1:0", "--clock", "real", "--log-level", "info",
    "--camera", "sim",
  ], { foxglove: true });
  return { proc, tcp: proc.tcp, fox: proc.fox, log: proc.log };
}

// A TCP monitor (PROTOCOL.md): hello, subscribe at the control rate, and
// every telemetry line kept by tick.
function tcpMonitor(port) {
  return new Promise((resolve, reject) => {
    const byTick = new Map();
    let ready = false;
    const sock = interop.obmsConnection(port, (m) => {
      if (m.type === "welcome") {
        sock.write(JSON.stringify({ type: "subscribe", id: 1, rate_hz: 1000 }) + "\n");
      } else if (m.type === "reply" && m.id === 1 && !ready) {
        ready = true;
        resolve({ sock, byTick });
      } else if (m.type === "telemetry") {
        byTick.set(m.tick, m);
      }
    });
    sock.on("error", reject);
    sock.write(JSON.stringify({ type: "hello", version: 1, role: "monitor", name: "fox-test" }) + "\n");
  });
}

function tcpRequest(mon, body) {
  mon.sock.write(JSON.stringify(body) + "\n");
}

// A Foxglove client with everything it receives recorded.
function foxClient(port) {
  const ws = new WebSocket(`ws://127.0.0.1:${port}`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const rec = { ws, client, channels: [], messages: new Map(), statuses: [], serverInfo: null, closed: null };
  rec.ready = new Promise((resolve) => {
    client.on("serverInfo", (info) => { rec.serverInfo = info; });
    client.on("advertise", (channels) => { rec.channels.push(...channels); resolve(rec); });
  });
  client.on("status", (s) => rec.statuses.push(s));
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const text = new TextDecoder().decode(data);
    if (!rec.messages.has(subscriptionId)) rec.messages.set(subscriptionId, []);
    rec.messages.get(subscriptionId).push({ timestamp, json: JSON.parse(text) });
  });
  client.on("close", (e) => { rec.closed = e; });
  client.on("error", () => {});
  return rec;
}

const close = (a, b, eps = 1e-9) => Math.abs(a - b) <= eps;
const toNs = (tS) => BigInt(Math.round(tS * 1e9));
const stampNs = (ts) => BigInt(ts.sec) * 1000000000n + BigInt(ts.nsec);

async function main() {
  const obms = await withTimeout(startObms(), 20000, "obms start");
  try {
    const mon = await withTimeout(tcpMonitor(obms.tcp), 5000, "TCP monitor");
    const fox = await withTimeout(foxClient(obms.fox).ready, 5000, "serverInfo/advertise");

    // ---- serverInfo and channels ----
    check(fox.serverInfo && fox.serverInfo.name === "obms", "serverInfo names the server obms");
    check(fox.serverInfo && Array.isArray(fox.serverInfo.capabilities) && fox.serverInfo.capabilities.length === 0,
          "no capabilities: monitor-only (no clientPublish, no services)");
    const byTopic = new Map(fox.channels.map((c) => [c.topic, c]));
    const want = {
      "/obms/telemetry": "obms.Telemetry", "/obms/sonar": "obms.SonarRanges", "/obms/pose": "foxglove.PoseInFrame",
      "/obms/truth": "foxglove.PoseInFrame", "/tf": "foxglove.FrameTransforms", "/obms/scene": "foxglove.SceneUpdate",
      "/obms/log": "foxglove.Log", "/obms/learner": "obms.Learner", "/obms/battery": "obms.BatteryState",
      "/obms/sonar_scan": "foxglove.LaserScan",
      "/obms/camera": "foxglove.CompressedImage", "/obms/camera_calibration": "foxglove.CameraCalibration",
    };
    for (const [topic, schemaName] of Object.entries(want)) {
      const c = byTopic.get(topic);
      check(c && c.schemaName === schemaName && c.encoding === "json" && c.schemaEncoding === "jsonschema",
            `channel ${topic} advertised as ${schemaName}, json / jsonschema`);
    }
    const ajv = new Ajv({ strict: false, allErrors: true });
    const validators = new Map();
    for (const c of fox.channels) {
      let ok = true;
      try { validators.set(c.id, ajv.compile(JSON.parse(c.schema))); } catch (e) { ok = false; }
      check(ok, `schema of ${c.topic} is a JSON Schema that compiles`);
    }

    // ---- subscribe to everything; an event on the way ----
    const subs = new Map();  // subscription id -> channel
    for (const c of fox.channels) subs.set(fox.client.subscribe(c.id), c);
    await sleep(1500);
    tcpRequest(mon, { type: "status", id: 2 });
    // An event: a mode change by a control client (idle -> idle is not one;
    // a lease grant is): connect a control client and leave.
    const ctl = net.connect(obms.tcp, "127.0.0.1");
    ctl.write(JSON.stringify({ type: "hello", version: 1, role: "control", name: "fox-ctl" }) + "\n");
    await sleep(500);
    ctl.destroy();
    await sleep(1000);

    const got = (topic) => {
      for (const [sub, c] of subs) if (c.topic === topic) return fox.messages.get(sub) || [];
      return [];
    };
    for (const c of fox.channels) {
      const msgs = got(c.topic);
      // The camera runs at [camera] rate_hz (10 Hz), not at the control rate.
      const least = c.topic.startsWith("/obms/camera") ? 10 : 20;
      if (c.topic !== "/obms/log") check(msgs.length >= least, `${c.topic}: ${msgs.length} messages in 3 s (>= ${least})`);
      const v = validators.get(c.id);
      const bad = msgs.filter((m) => v && !v(m.json));
      check(msgs.length > 0 && bad.length === 0,
            `${c.topic}: every message validates against its schema` +
            (bad.length ? ` (${bad.length} do not: ${ajv.errorsText(v.errors)})` : ""));
    }

    // ---- wall-clock time: one Unix offset from the control clock ----
    const teleMsgs = got("/obms/telemetry");
    const offset = teleMsgs.length ? teleMsgs[0].timestamp - toNs(teleMsgs[0].json.t) : 0n;
    const nowNs = BigInt(Date.now()) * 1000000n;
    check(offset > 0n && (nowNs - offset - toNs(teleMsgs[0].json.t) < 3600n * 1000000000n),
          "message log times are Unix time (within an hour of now), not control-clock time");
    // ---- the values equal TCP telemetry of the same tick ----
    let compared = 0, mismatches = 0;
    for (const m of got("/obms/telemetry")) {
      const t = mon.byTick.get(m.json.tick);
      if (!t) continue;
      compared += 1;
      const same = t.t === m.json.t && JSON.stringify(t.sonar_m) === JSON.stringify(m.json.sonar_m) &&
                   t.mode === m.json.mode && JSON.stringify(t.pose) === JSON.stringify(m.json.pose) &&
                   JSON.stringify(t.truth) === JSON.stringify(m.json.truth) && m.timestamp === toNs(t.t) + offset;
      if (!same) mismatches += 1;
    }
    check(compared >= 20 && mismatches === 0, `/obms/telemetry equals TCP telemetry tick by tick (${compared} ticks, ${mismatches} differ)`);
    // Stamps in the payloads are the same Unix time as the log times.
    const tcpByT = new Map([...mon.byTick.values()].map((t) => [toNs(t.t) + offset, t]));
    let sonarCompared = 0, sonarBad = 0;
    for (const m of got("/obms/sonar")) {
      const t = tcpByT.get(stampNs(m.json.timestamp));
      if (!t) continue;
      sonarCompared += 1;
      if (JSON.stringify(t.sonar_m) !== JSON.stringify(m.json.ranges_m) || m.json.angles_deg.length !== t.sonar_m.length) sonarBad += 1;
    }
    check(sonarCompared >= 20 && sonarBad === 0, `/obms/sonar ranges equal TCP sonar_m (${sonarCompared} ticks, ${sonarBad} differ)`);
    let poseCompared = 0, poseBad = 0;
    for (const m of got("/obms/pose")) {
      const t = tcpByT.get(stampNs(m.json.timestamp));
      if (!t || !t.pose) continue;
      poseCompared += 1;
      const q = m.json.pose.orientation;
      const yawDeg = (2 * Math.atan2(q.z, q.w) * 180) / Math.PI;
      const dh = ((yawDeg - t.pose.heading_deg + 540) % 360) - 180;
      if (m.json.frame_id !== "odom" || !close(m.json.pose.position.x, t.pose.x) || !close(m.json.pose.position.y, t.pose.y) ||
          Math.abs(dh) > 1e-6) poseBad += 1;
    }
    check(poseCompared >= 20 && poseBad === 0, `/obms/pose equals TCP pose (${poseCompared} ticks, ${poseBad} differ)`);
    let truthCompared = 0, truthBad = 0;
    for (const m of got("/obms/truth")) {
      const t = tcpByT.get(stampNs(m.json.timestamp));
      if (!t || !t.truth) continue;
      truthCompared += 1;
      if (m.json.frame_id !== "world" || !close(m.json.pose.position.x, t.truth.x) || !close(m.json.pose.position.y, t.truth.y)) truthBad += 1;
    }
    check(truthCompared >= 20 && truthBad === 0, `/obms/truth equals TCP truth (${truthCompared} ticks, ${truthBad} differ)`);
    const tf = got("/tf");
    const edge = (m, parent, child) => m.json.transforms.find((x) => x.parent_frame_id === parent && x.child_frame_id === child);
    check(tf.length > 0 && tf.every((m) => edge(m, "odom", "base_link") && edge(m, "world", "odom") && edge(m, "base_link", "sonar_3")),
          "/tf: one tree, world -> odom -> base_link -> sonar_<i>");
    // base_link -> camera from [camera] mount_* (defaults: 0.2 m ahead, 0.5 m up, level): the optical frame.
    const camEdge = (m) => edge(m, "base_link", "camera");
    check(tf.every((m) => {
      const c = camEdge(m);
      return c && close(c.translation.x, 0.2) && close(c.translation.y, 0) && close(c.translation.z, 0.5) &&
        close(c.rotation.x, -0.5) && close(c.rotation.y, 0.5) && close(c.rotation.z, -0.5) && close(c.rotation.w, 0.5);
    }), "/tf: base_link -> camera at the default mount, rotated into the optical frame");
    let tfCompared = 0, tfBad = 0;
    for (const m of tf) {
      const t = tcpByT.get(stampNs(edge(m, "odom", "base_link").timestamp));
      if (!t || !t.truth || !t.pose) continue;
      tfCompared += 1;
      // world -> odom chained with odom -> base_link is the true pose.
      const w = edge(m, "world", "odom");
      const a = 2 * Math.atan2(w.rotation.z, w.rotation.w);
      const x = w.translation.x + Math.cos(a) * t.pose.x - Math.sin(a) * t.pose.y;
      const y = w.translation.y + Math.sin(a) * t.pose.x + Math.cos(a) * t.pose.y;
      if (!close(x, t.truth.x, 1e-9) || !close(y, t.truth.y, 1e-9)) tfBad += 1;
    }
    check(tfCompared >= 20 && tfBad === 0, `/tf world -> odom -> base_link puts the robot on its true pose (${tfCompared} ticks, ${tfBad} differ)`);
    let scanCompared = 0, scanBad = 0;
    for (const m of got("/obms/sonar_scan")) {
      const t = tcpByT.get(stampNs(m.json.timestamp));
      if (!t) continue;
      scanCompared += 1;
      if (m.json.frame_id !== "base_link" || m.json.ranges.length !== t.sonar_m.length ||
          !close(m.json.start_angle, -Math.PI / 2) || !close(m.json.end_angle, Math.PI / 2)) scanBad += 1;
    }
    check(scanCompared >= 20 && scanBad === 0, `/obms/sonar_scan: a LaserScan of every sonar per tick (${scanCompared} ticks)`);
    const scenes = got("/obms/scene");
    const withWorld = scenes.filter((m) => m.json.entities.some((e) => e.id === "world"));
    check(withWorld.length >= 1 && withWorld[0].json.entities.find((e) => e.id === "world").lines[0].points.length >= 2,
          `/obms/scene carries the world's walls (${withWorld.length} of ${scenes.length} messages)`);
    check(scenes.every((m) => m.json.entities.some((e) => e.id === "robot" && e.frame_id === "base_link")),
          "/obms/scene carries the robot in base_link every message");
    let learnerBad = 0, learnerCompared = 0;
    for (const m of got("/obms/learner")) {
      const t = tcpByT.get(stampNs(m.json.timestamp));
      if (!t) continue;
      learnerCompared += 1;
      if (m.json.units !== t.units || m.json.mode !== t.mode || JSON.stringify(m.json.wheel_cmd_rad_s) !== JSON.stringify(t.wheel_cmd_rad_s)) learnerBad += 1;
    }
    check(learnerCompared >= 20 && learnerBad === 0, `/obms/learner equals TCP units, mode, wheel_cmd (${learnerCompared} ticks)`);
    let batteryCompared = 0, batteryBad = 0;
    for (const m of got("/obms/battery")) {
      const t = tcpByT.get(stampNs(m.json.timestamp));
      if (!t || !t.battery) continue;
      batteryCompared += 1;
      if (m.json.level !== t.battery.level || m.json.voltage !== t.battery.voltage_v || m.json.current !== t.battery.current_a ||
          m.json.percentage !== t.battery.charge || !(m.json.voltage > 20 && m.json.voltage < 30)) batteryBad += 1;
    }
    check(batteryCompared >= 20 && batteryBad === 0,
          `/obms/battery equals TCP battery: level, voltage, current, charge (${batteryCompared} ticks, ${batteryBad} differ)`);
    // ---- the camera: JPEG frames, decoded far enough to know their size ----
    const frames = got("/obms/camera");
    let jpegBad = 0, stampBad = 0;
    const sizes = new Set();
    for (const m of frames) {
      const b = Buffer.from(m.json.data, "base64");
      // SOI first, EOI last; the baseline frame header (SOF0, FFC0) says
      // height then width, big-endian, after its length and precision.
      const sof = b.indexOf(Buffer.from([0xff, 0xc0]));
      const ok = m.json.format === "jpeg" && m.json.frame_id === "camera" && b.length > 1000 &&
                 b[0] === 0xff && b[1] === 0xd8 && b[b.length - 2] === 0xff && b[b.length - 1] === 0xd9 && sof > 0;
      if (!ok) { jpegBad += 1; continue; }
      sizes.add(`${b.readUInt16BE(sof + 7)}x${b.readUInt16BE(sof + 5)}`);
      if (!tcpByT.has(stampNs(m.json.timestamp)) || m.timestamp !== stampNs(m.json.timestamp)) stampBad += 1;
    }
    check(frames.length > 0 && jpegBad === 0, `/obms/camera: every frame is a JPEG (SOI, SOF0, EOI) (${frames.length} frames, ${jpegBad} not)`);
    check(sizes.size === 1 && sizes.has("320x240"), `/obms/camera: the JPEG's SOF0 says 320x240 (${[...sizes].join(", ")})`);
    check(stampBad === 0, `/obms/camera: each frame is stamped with the (Unix) time of a tick (${stampBad} are not)`);
    const cal = got("/obms/camera_calibration");
    const fx = 160 / Math.tan((30 * Math.PI) / 180);  // sim::CameraOptions: 60 deg horizontal field of view
    check(cal.length > 0 && cal.every((m) => m.json.width === 320 && m.json.height === 240 && m.json.frame_id === "camera" &&
                                      close(m.json.K[0], fx, 1e-6) && close(m.json.K[4], fx, 1e-6) && m.json.K[2] === 160 &&
                                      m.json.K[5] === 120 && m.json.P[0] === m.json.K[0] && m.json.K[8] === 1),
          `/obms/camera_calibration: 320x240, fx = fy = ${fx.toFixed(3)} px, principal point at the centre`);

    const logs = got("/obms/log");
    check(logs.some((m) => m.json.name === "obms.lease" && m.json.level === 2 && JSON.parse(m.json.message).event === "lease"),
          `/obms/log carries the lease events (${logs.length} log messages)`);

    // ---- unsubscribe stops a channel ----
    const [telSub] = [...subs].find(([, c]) => c.topic === "/obms/telemetry");
    fox.client.unsubscribe(telSub);
    await sleep(300);
    const before = got("/obms/telemetry").length;
    await sleep(600);
    check(got("/obms/telemetry").length === before, "unsubscribe stops that channel's messages");
    const [camSub] = [...subs].find(([, c]) => c.topic === "/obms/camera");
    fox.client.unsubscribe(camSub);
    await sleep(300);
    const camBefore = got("/obms/camera").length;
    await sleep(600);
    check(got("/obms/camera").length === camBefore, "unsubscribing /obms/camera stops its frames");

    // ---- bad input: a status each, the connection survives ----
    const bad = foxClient(obms.fox);
    await withTimeout(bad.ready, 5000, "second client");
    bad.ws.send("{not json");
    bad.ws.send(JSON.stringify({ op: "advertise", channels: [] }));
    bad.ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 999 }] }));
    bad.ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: "x", channelId: 1 }] }));
    bad.ws.send(JSON.stringify({ noop: 1 }));
    bad.ws.send(Buffer.from([1, 0, 0, 0, 0, 1, 2, 3]));
    await sleep(500);
    const errors = bad.statuses.filter((s) => s.level === 2);
    check(errors.length === 6, `six bad messages, six error statuses (${bad.statuses.map((s) => s.message).join(" | ")})`);
    check(errors.some((s) => /not supported/.test(s.message)) && errors.some((s) => /not advertised/.test(s.message)),
          "the statuses say what is wrong");
    check(bad.closed === null, "the connection survives bad messages");
    const sub = bad.client.subscribe(fox.channels.find((c) => c.topic === "/obms/learner").id);
    await sleep(400);
    check((bad.messages.get(sub) || []).length > 0, "and still works after them");

    // ---- oversize frame: closed with 1009; others undisturbed ----
    const big = foxClient(obms.fox);
    await withTimeout(big.ready, 5000, "third client");
    big.ws.send("x".repeat(70000));
    await sleep(500);
    check(big.closed !== null && big.closed.code === 1009, `an oversize frame closes that connection with 1009 (got ${big.closed && big.closed.code})`);

    // ---- a client that stops reading disturbs no one ----
    const stall = foxClient(obms.fox);
    await withTimeout(stall.ready, 5000, "stalling client");
    // Forty subscriptions of the scene (a few kB each per tick) outgrow the
    // socket buffers within the stall, so obms's queue for it must drop.
    const sceneId = stall.channels.find((c) => c.topic === "/obms/scene").id;
    for (let i = 0; i < 40; i += 1) stall.client.subscribe(sceneId);
    await sleep(200);
    stall.ws._socket.pause();  // stops reading: the server's queue for it fills
    const learnerSub = sub;
    const n0 = (bad.messages.get(learnerSub) || []).length;
    const ticks0 = mon.byTick.size;
    await sleep(3000);
    const n1 = (bad.messages.get(learnerSub) || []).length;
    const ticks1 = mon.byTick.size;
    check(n1 - n0 >= 50, `another Foxglove client kept receiving (${n1 - n0} messages in 3 s at 20 Hz)`);
    check(ticks1 - ticks0 >= 50, `the TCP monitor kept receiving (${ticks1 - ticks0} telemetry lines in 3 s)`);
    stall.ws.terminate();
    await sleep(300);
    const dropped = /foxglove client \d+ \([^)]*\) disconnected \((\d+) messages dropped\)/g;
    let most = 0;
    for (const m of obms.log().matchAll(dropped)) most = Math.max(most, Number(m[1]));
    if (most === 0) console.log(obms.log().split("\n").filter((l) => /foxglove/.test(l)).join("\n"));
    check(most > 0, `the stalled client's queue lost its oldest messages (${most} dropped), nothing else did`);

    // ---- no subprotocol: refused ----
    const plain = new WebSocket(`ws://127.0.0.1:${obms.fox}`);
    const refused = await new Promise((resolve) => {
      plain.on("unexpected-response", (_req, res) => resolve(res.statusCode));
      plain.on("open", () => resolve("open"));
      plain.on("error", () => resolve("error"));
    });
    check(refused === 400, `a WebSocket without foxglove.websocket.v1 is refused with 400 (got ${refused})`);
    // A plain GET is answered.
    const page = await new Promise((resolve) => {
      require("http").get(`http://127.0.0.1:${obms.fox}/`, (res) => {
        let body = "";
        res.on("data", (d) => (body += d));
        res.on("end", () => resolve({ code: res.statusCode, body }));
      }).on("error", () => resolve({ code: 0, body: "" }));
    });
    check(page.code === 200, `GET / is answered (${page.code})`);

    // ---- obms still serves, and says goodbye to bridge clients on SIGTERM ----
    const stillThere = mon.byTick.size;
    await sleep(300);
    check(mon.byTick.size > stillThere, "obms still runs after all of it");
    for (const c of [fox, bad]) c.closed = null;
    obms.proc.kill("SIGTERM");
    const code = await new Promise((resolve) => obms.proc.on("exit", resolve));
    await sleep(200);
    check(code === 0, `obms exits 0 on SIGTERM (${code})`);
    check(bad.closed !== null, "bridge clients are closed at shutdown");
    // The bridge has its own thread: the server's last event still reaches
    // its clients before their close (1001, going away).
    const shutdownLogs = got("/obms/log").filter((m) => m.json.name === "obms.shutdown");
    check(shutdownLogs.length === 1 && fox.closed !== null && fox.closed.code === 1001,
          `the shutdown event reaches /obms/log, then the close 1001 (${shutdownLogs.length} event(s), close ${fox.closed && fox.closed.code})`);
    mon.sock.destroy();
  } catch (e) {
    fail(e.message);
    console.log(obms.log().split("\n").slice(-20).join("\n"));
    obms.proc.kill("SIGKILL");
  }
  finish();
}

main().catch((e) => {
  console.log(`FAIL ${e.stack || e}`);
  process.exit(1);
});
