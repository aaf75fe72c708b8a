// Interop test of `obms-store export --format mcap --profile ros2` with the
// published readers: @mcap/core reads the file (zstd chunks, decompressed by
// @foxglove/wasm-zstd; and an lz4 export by @foxglove/wasm-lz4), and each
// message is decoded by @foxglove/rosmsg2-serialization from the ros2msg
// schema in the file (parsed by @foxglove/rosmsg), as Foxglove opens a
// rosbag2 recording. The values must equal the CSV export of the same
// session, message by message: the battery (/battery_state) against the CSV
// export's battery columns, and the camera frames the session recorded
// (obms --camera sim) as /camera/image_raw/compressed, the stored JPEG
// bytes, each with its /camera/camera_info.
// Usage: node mcap_ros2_test.js OBMS OBMS_STORE REPO_ROOT
"use strict";

const { spawn, execFileSync } = require("child_process");
const { check, finish, sleep } = require("../support/interop");
const fs = require("fs");
const os = require("os");
const path = require("path");
let McapIndexedReader, parse, MessageReader, Zstd, decompressLZ4;
try {
  ({ McapIndexedReader } = require("@mcap/core"));
  ({ parse } = require("@foxglove/rosmsg"));
  ({ MessageReader } = require("@foxglove/rosmsg2-serialization"));
  Zstd = require("@foxglove/wasm-zstd");
  decompressLZ4 = require("@foxglove/wasm-lz4");
} catch (e) {
  console.error(`FAIL the npm packages are missing (${e.message}): run \`npm ci\` in tests/foxglove (scripts/test does)`);
  process.exit(1);
}

const [obmsBin, storeBin, root] = process.argv.slice(2);
function bufferReadable(buf) {
  return {
    size: async () => BigInt(buf.length),
    read: async (offset, length) => new Uint8Array(buf.buffer, buf.byteOffset + Number(offset), Number(length)),
  };
}
const decompressHandlers = {
  zstd: (data, size) => Zstd.decompress(data, Number(size)),
  lz4: (data, size) => decompressLZ4(data, Number(size)),
};

async function record(dir, extra = ["--camera", "sim"]) {
  const db = path.join(dir, "obms.db");
  const proc = spawn(obmsBin, ["--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"), "--listen", "127.0.0.1:0",
                               "--db", db, "--model-dir", path.join(dir, "models"), "--clock", "real", ...extra]);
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

async function readAll(file) {
  const reader = await McapIndexedReader.Initialize({ readable: bufferReadable(fs.readFileSync(file)), decompressHandlers });
  const readers = new Map();  // schema id -> MessageReader
  for (const [id, s] of reader.schemasById) {
    readers.set(id, new MessageReader(parse(new TextDecoder().decode(s.data), { ros2: true })));
  }
  const byTopic = new Map();
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const c = reader.channelsById.get(m.channelId);
    if (!byTopic.has(c.topic)) byTopic.set(c.topic, []);
    byTopic.get(c.topic).push({ logTime: m.logTime, msg: readers.get(c.schemaId).readMessage(m.data) });
  }
  return { reader, byTopic };
}

const stampNs = (s) => BigInt(s.sec) * 1000000000n + BigInt(s.nanosec);

async function main() {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "obms-mcap-ros2-"));
  try {
    await Zstd.isLoaded;
    await decompressLZ4.isLoaded;
    const db = await record(dir);
    const file = path.join(dir, "s1.mcap");
    execFileSync(storeBin, ["export", "1", "--db", db, "--format", "mcap", "--profile", "ros2", "--chunk-bytes", "32768", "-o", file],
                 { stdio: "pipe" });
    const csv = csvRows(execFileSync(storeBin, ["export", "1", "--db", db, "-o", "-"], { stdio: ["ignore", "pipe", "pipe"] }).toString());
    check(csv.length >= 20, `the session has ${csv.length} samples`);

    const { reader, byTopic } = await readAll(file);
    check(reader.header.profile === "ros2", `the MCAP profile is ros2 (${reader.header.profile})`);
    check(reader.chunkIndexes.length >= 2 && reader.chunkIndexes.every((c) => c.compression === "zstd" && c.compressedSize < c.uncompressedSize),
          `chunks are zstd-compressed (${reader.chunkIndexes.length} chunks)`);
    const want = {
      "/odom": "nav_msgs/msg/Odometry", "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
      "/joint_states": "sensor_msgs/msg/JointState", "/sonar/sonar_0": "sensor_msgs/msg/Range", "/bumpers": "std_msgs/msg/UInt32",
      "/compass": "std_msgs/msg/Float64", "/obms/mode": "std_msgs/msg/String",
      "/battery_state": "sensor_msgs/msg/BatteryState", "/camera/image_raw/compressed": "sensor_msgs/msg/CompressedImage",
      "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
    };
    const channels = new Map([...reader.channelsById.values()].map((c) => [c.topic, c]));
    for (const [topic, type] of Object.entries(want)) {
      const c = channels.get(topic);
      const s = c && reader.schemasById.get(c.schemaId);
      check(c && c.messageEncoding === "cdr" && s && s.name === type && s.encoding === "ros2msg", `${topic}: cdr, schema ${type} (ros2msg)`);
    }
    for (const topic of ["/odom", "/tf", "/joint_states", "/sonar/sonar_0", "/sonar/sonar_6", "/bumpers", "/compass"]) {
      const n = (byTopic.get(topic) || []).length;
      check(n === csv.length, `${topic}: ${n} messages, one per sample (${csv.length})`);
    }
    check((byTopic.get("/tf_static") || []).length === 1, "/tf_static: once, at the start");

    // Message by message against the database (CSV export of the same session).
    const odom = byTopic.get("/odom");
    const first = odom[0];
    const offset = stampNs(first.msg.header.stamp) - BigInt(Math.round(Number(csv[0]["t_s [s]"]) * 1e9));
    check(Math.abs(Number(BigInt(Date.now()) * 1000000n - offset)) / 1e9 < 3600, "stamps are Unix time (the session's start)");
    let bad = 0, compared = 0;
    const sonar0 = byTopic.get("/sonar/sonar_0"), tf = byTopic.get("/tf"), compass = byTopic.get("/compass");
    for (let i = 0; i < csv.length; i += 1) {
      const row = csv[i];
      const o = odom[i].msg;
      compared += 1;
      const d = stampNs(o.header.stamp) - offset - BigInt(Math.round(Number(row["t_s [s]"]) * 1e9));
      if (d > 10n || d < -10n) bad += 1;
      if (odom[i].logTime !== stampNs(o.header.stamp)) bad += 1;
      if (o.header.frame_id !== "odom" || o.child_frame_id !== "base_link") bad += 1;
      if (Math.abs(o.pose.pose.position.x - Number(row["pose_x [m]"])) > 1e-9) bad += 1;
      if (Math.abs(o.pose.pose.position.y - Number(row["pose_y [m]"])) > 1e-9) bad += 1;
      if (Math.abs(sonar0[i].msg.range - Number(row["sonar_0 [m]"])) > 1e-6 || sonar0[i].msg.header.frame_id !== "sonar_0") bad += 1;
      const chain = tf[i].msg.transforms;
      if (chain.length !== 2 || chain[0].header.frame_id !== "world" || chain[1].child_frame_id !== "base_link") bad += 1;
      const w = chain[0].transform, a = 2 * Math.atan2(w.rotation.z, w.rotation.w);
      const px = o.pose.pose.position.x, py = o.pose.pose.position.y;
      if (Math.abs(w.translation.x + Math.cos(a) * px - Math.sin(a) * py - Number(row["truth_x [m]"])) > 1e-6) bad += 1;
      if (Math.abs(compass[i].msg.data * 180 / Math.PI - Number(row["compass [deg]"])) > 1e-6) bad += 1;
    }
    check(compared === csv.length && bad === 0, `odom, sonar, tf and compass equal the database for every sample (${compared}, ${bad} differences)`);
    const modes = byTopic.get("/obms/mode");
    check(modes.length >= 1 && modes[0].msg.data === csv[0].mode, `/obms/mode: ${modes.map((m) => m.msg.data).join(", ")}`);

    // The battery, message by message against the CSV export's battery
    // columns (float32 in the message; ROS counts discharge negative).
    const withBattery = csv.filter((row) => row.battery_present === "1");
    const battery = byTopic.get("/battery_state") || [];
    check(withBattery.length === csv.length && battery.length === withBattery.length,
          `/battery_state: ${battery.length} messages, one per sample with a battery (${withBattery.length} of ${csv.length})`);
    const f32 = (a, cell, sign = 1) => (cell === "" ? Number.isNaN(a) : Math.abs(a - Math.fround(sign * Number(cell))) <= 1e-6 * Math.max(1, Math.abs(a)));
    let batteryBad = 0;
    battery.forEach((m, i) => {
      const row = withBattery[i], b = m.msg;
      if (!row) { batteryBad += 1; return; }
      if (!f32(b.voltage, row["battery_voltage [V]"]) || !f32(b.current, row["battery_current [A]"], -1)) batteryBad += 1;
      if (!f32(b.percentage, row["battery_charge [1]"]) || !f32(b.temperature, row["battery_temperature [degC]"])) batteryBad += 1;
      if (b.present !== true || b.header.frame_id !== "base_link" || m.logTime !== stampNs(b.header.stamp)) batteryBad += 1;
      const d = stampNs(b.header.stamp) - offset - BigInt(Math.round(Number(row["t_s [s]"]) * 1e9));
      if (d > 10n || d < -10n) batteryBad += 1;
    });
    check(battery.length > 0 && batteryBad === 0,
          `every /battery_state equals its sample's battery columns (${battery.length} messages, ${batteryBad} differences)`);
    check(battery.length > 0 && battery[0].msg.power_supply_health === 1 && battery[0].msg.voltage > 20,
          `a full simulated pack is GOOD (health ${battery.length ? battery[0].msg.power_supply_health : "none"})`);

    // The camera frames: each stored JPEG byte for byte at its capture time, with its CameraInfo.
    const stored = execFileSync("sqlite3", [db, "SELECT capture_t_ns || ' ' || width || ' ' || height || ' ' || hex(data) FROM camera_frames WHERE session_id = 1 ORDER BY capture_t_ns"])
      .toString().trim().split("\n").filter((l) => l.length > 0).map((l) => l.split(" "));
    check(stored.length >= 2, `the session recorded camera frames (${stored.length})`);
    const images = byTopic.get("/camera/image_raw/compressed") || [];
    const infos = byTopic.get("/camera/camera_info") || [];
    check(images.length === stored.length && infos.length === stored.length,
          `/camera/image_raw/compressed: ${images.length} images and ${infos.length} camera_info for ${stored.length} stored frames`);
    let sameBytes = 0;
    images.forEach((m, i) => {
      const f = stored[i], im = m.msg, info = infos[i] && infos[i].msg;
      if (!f || !info) return;
      const at = stampNs(im.header.stamp);
      if (im.format === "jpeg" && im.header.frame_id === "camera" && Buffer.from(im.data).toString("hex").toUpperCase() === f[3] &&
          m.logTime === at && Math.abs(Number(at - offset - BigInt(f[0]))) <= 1000 && stampNs(info.header.stamp) === at &&
          info.header.frame_id === "camera" && info.width === Number(f[1]) && info.height === Number(f[2]) &&
          info.distortion_model === "plumb_bob" && info.k[0] > 0 && info.k[8] === 1 && info.p[0] === info.k[0]) sameBytes += 1;
    });
    check(sameBytes === stored.length, `every image is its stored JPEG at its capture time, with its camera_info (${sameBytes} of ${stored.length})`);

    // A session without a battery (the simulated pack off) and without
    // frames: no /battery_state and no camera topics, not empty ones.
    const conf = path.join(dir, "nobattery.toml");
    fs.writeFileSync(conf, "[hal.sim.battery]\nenabled = false\n");
    await record(dir, ["--config", conf]);
    const csv2 = csvRows(execFileSync(storeBin, ["export", "2", "--db", db, "-o", "-"], { stdio: ["ignore", "pipe", "pipe"] }).toString());
    check(csv2.length >= 20 && csv2.every((row) => row.battery_present === "0"), `session 2 has no battery (${csv2.length} samples)`);
    const file2 = path.join(dir, "s2.mcap");
    execFileSync(storeBin, ["export", "2", "--db", db, "--format", "mcap", "--profile", "ros2", "-o", file2], { stdio: "pipe" });
    const s2 = await readAll(file2);
    const topics2 = [...s2.reader.channelsById.values()].map((c) => c.topic);
    check(topics2.includes("/odom") && !topics2.some((t) => t === "/battery_state" || t.startsWith("/camera/")),
          `without a battery and frames the export lists no /battery_state and no camera topic (${topics2.join(" ")})`);

    // The same session with lz4 chunks reads the same.
    const lz4 = path.join(dir, "s1-lz4.mcap");
    execFileSync(storeBin, ["export", "1", "--db", db, "--format", "mcap", "--profile", "ros2", "--compression", "lz4", "-o", lz4], { stdio: "pipe" });
    const l = await readAll(lz4);
    check(l.reader.chunkIndexes.every((c) => c.compression === "lz4"), "lz4 chunks");
    check(JSON.stringify(l.byTopic.get("/odom").map((m) => m.msg.pose)) === JSON.stringify(odom.map((m) => m.msg.pose)),
          "the lz4 export decodes to the same odometry");
    const plain = path.join(dir, "s1-none.mcap");
    execFileSync(storeBin, ["export", "1", "--db", db, "--format", "mcap", "--profile", "ros2", "--compression", "none", "-o", plain], { stdio: "pipe" });
    const sizes = { zstd: fs.statSync(file).size, lz4: fs.statSync(lz4).size, none: fs.statSync(plain).size };
    console.log(`sizes of ${csv.length} samples: zstd ${sizes.zstd}, lz4 ${sizes.lz4}, none ${sizes.none} bytes`);
    check(sizes.zstd < sizes.none && sizes.lz4 < sizes.none, "compressed exports are smaller");
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

main().then(finish, (e) => { console.error(`FAIL ${e.stack || e}`); process.exit(1); });
