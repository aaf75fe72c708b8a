// bench_fleet: N simulated robots (obms --mqtt) through one mosquitto on
// this machine, watched by one subscriber on obms/#. Reports messages per
// second through the broker, end-to-end latency of telemetry (obms hands it
// to libmosquitto -> the subscriber has it; both on this machine's clock),
// p50/p99/max, and CPU of the broker and of the obms processes.
// Usage: node tools/bench_fleet/bench_fleet.js [--robots 20] [--seconds 30] [--rate 5] [--build build] [--nagle]
// The broker runs with set_tcp_nodelay true (as proto/MQTT.md recommends);
// --nagle leaves mosquitto's default (Nagle on towards subscribers).
"use strict";
const { spawn } = require("child_process");
const fs = require("fs");
const net = require("net");
const os = require("os");
const path = require("path");
const root = path.resolve(__dirname, "../..");
const mqtt = require(path.join(root, "tests/fleet/node_modules/mqtt"));

const arg = (name, def) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : def;
};
const robots = Number(arg("robots", 20)), seconds = Number(arg("seconds", 30)), rate = Number(arg("rate", 5));
const build = arg("build", "build");
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const hz = 100;  // USER_HZ on Linux
function cpuSeconds(pid) {
  const f = fs.readFileSync(`/proc/${pid}/stat`, "utf8");
  const parts = f.slice(f.lastIndexOf(")") + 2).split(" ");
  return (Number(parts[11]) + Number(parts[12])) / hz;  // utime + stime
}
function freePort() {
  return new Promise((resolve) => {
    const s = net.createServer().listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => resolve(p)); });
  });
}
const pct = (a, q) => { const s = [...a].sort((x, y) => x - y); return s.length ? s[Math.min(s.length - 1, Math.floor(q * s.length))] : NaN; };

async function main() {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "bench-fleet-"));
  fs.chmodSync(dir, 0o755);
  const port = await freePort();
  fs.writeFileSync(path.join(dir, "m.conf"), `listener ${port} 127.0.0.1\npersistence false\nallow_anonymous true\nmax_queued_messages 100000\n${process.argv.includes("--nagle") ? "" : "set_tcp_nodelay true\n"}`);
  const broker = spawn("mosquitto", ["-c", path.join(dir, "m.conf")]);
  await sleep(300);
  const procs = [];
  for (let i = 0; i < robots; i += 1) {
    const conf = path.join(dir, `r${i}.toml`);
    fs.writeFileSync(conf, `[mqtt]\nenabled = true\nbroker = "127.0.0.1:${port}"\nname = "robot${i}"\ntelemetry_rate_hz = ${rate}\n`);
    procs.push(spawn(path.join(root, build, "bin/obms"), ["--config", conf, "--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"),
                                                         "--listen", "127.0.0.1:0", "--clock", "real", "--log-level", "warn"]));
  }
  let messages = 0, telemetry = 0;
  const latency = [];
  const sub = mqtt.connect(`mqtt://127.0.0.1:${port}`);
  sub.on("connect", () => sub.subscribe("obms/#", { qos: 0 }));
  let measuring = false;
  sub.on("message", (topic, payload) => {
    if (!measuring) return;
    messages += 1;
    if (topic.endsWith("/telemetry")) {
      telemetry += 1;
      const now = performance.timeOrigin + performance.now();
      const j = JSON.parse(payload.toString());
      if (typeof j.sent_unix_ms === "number") latency.push(now - j.sent_unix_ms);
    }
  });
  await sleep(3000);  // every robot connected and publishing
  const c0 = { broker: cpuSeconds(broker.pid), obms: procs.reduce((a, p) => a + cpuSeconds(p.pid), 0) };
  measuring = true;
  const t0 = Date.now();
  await sleep(seconds * 1000);
  measuring = false;
  const wall = (Date.now() - t0) / 1000;
  const c1 = { broker: cpuSeconds(broker.pid), obms: procs.reduce((a, p) => a + cpuSeconds(p.pid), 0) };
  console.log(`bench_fleet: ${robots} robots, telemetry ${rate} Hz each, one subscriber on obms/#, ${wall.toFixed(1)} s measured, ${os.cpus().length} cores`);
  console.log(`messages through the broker to the subscriber: ${(messages / wall).toFixed(0)} /s (telemetry ${(telemetry / wall).toFixed(0)} /s, expected ${robots * rate})`);
  console.log(`telemetry latency obms -> subscriber [ms]: p50 ${pct(latency, 0.5).toFixed(2)}  p99 ${pct(latency, 0.99).toFixed(2)}  max ${Math.max(...latency).toFixed(2)}  (n=${latency.length})`);
  console.log(`CPU: mosquitto ${(100 * (c1.broker - c0.broker) / wall).toFixed(1)} % of one core; obms ${(100 * (c1.obms - c0.obms) / wall).toFixed(1)} % in all (${(100 * (c1.obms - c0.obms) / wall / robots).toFixed(1)} % each, simulator and control loop included)`);
  sub.end(true);
  for (const p of procs) p.kill("SIGTERM");
  await sleep(500);
  broker.kill("SIGTERM");
  fs.rmSync(dir, { recursive: true, force: true });
}
main();
