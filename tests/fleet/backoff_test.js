// The MQTT publisher's reconnect backoff against brokers that misbehave
// (issue 27, proto/MQTT.md "When the broker goes away"): fake brokers on
// loopback ports that (a) accept the TCP connection and close it at once,
// (b) answer the CONNECT with garbage and keep the socket open, (c) accept
// the MQTT connection (CONNACK 0) and drop it 200 ms later. Three real obms
// (simulator) publish to them with reconnect_min_s 1 and reconnect_max_s 8:
// each must wait 1, 2, 4 s between attempts (about 4 attempts in 9 s, not
// one a second), and log at most two lines about it, naming the failure.
// Plain node, no broker needed.
// Usage: node backoff_test.js OBMS REPO_ROOT
"use strict";

const interop = require("../support/interop");

const { check, fail, finish, sleep, until, freePort } = interop;
const fs = require("fs");
const net = require("net");
const os = require("os");
const path = require("path");

const [obmsBin, root] = process.argv.slice(2);
if (!obmsBin || !root) {
  console.error("usage: node backoff_test.js OBMS REPO_ROOT");
  process.exit(2);
}
const dir = fs.mkdtempSync(path.join(os.tmpdir(), "obms-mqtt-backoff-"));
const kWindowMs = 9000;

// A fake broker: `onConnection(socket)` says how it misbehaves; the times of
// the connections it saw are kept.
function fakeBroker(port, onConnection) {
  const seen = [];
  const server = net.createServer((s) => {
    seen.push(Date.now());
    s.on("error", () => {});
    onConnection(s);
  });
  server.listen(port, "127.0.0.1");
  return { server, seen };
}

const kinds = {
  "accept-close": (s) => s.destroy(),
  // 0xff as a fixed header, then a remaining length that never ends: a
  // protocol error for any MQTT client.
  garbage: (s) => s.once("data", () => s.write(Buffer.from([0xff, 0xff, 0xff, 0xff, 0xff, 0x01, 0x02]))),
  "connack-drop": (s) => s.once("data", () => {
    s.write(Buffer.from([0x20, 0x02, 0x00, 0x00]));  // CONNACK, session present 0, return code 0
    setTimeout(() => s.destroy(), 200);
  }),
};

async function main() {
  const runs = [];
  const procs = [];
  try {
    for (const [kind, behave] of Object.entries(kinds)) {
      const port = await freePort();
      const broker = fakeBroker(port, behave);
      const conf = path.join(dir, `${kind}.toml`);
      fs.writeFileSync(conf, `[mqtt]\nenabled = true\nbroker = "127.0.0.1:${port}"\nname = "r-${kind}"\n` +
                             "keepalive_s = 5.0\nreconnect_min_s = 1.0\nreconnect_max_s = 8.0\n");
      const proc = await interop.startObms(obmsBin, ["--config", conf, "--hal", "sim", "--world",
                                                     path.join(root, "etc/worlds/corridor.json"),
                                                     "--listen", "127.0.0.1:0", "--clock", "real"]);
      procs.push(proc);
      runs.push({ kind, broker, proc });
    }
    await until(() => runs.every((r) => r.broker.seen.length > 0), 5000);
    await sleep(kWindowMs + 500);
    for (const r of runs) {
      const first = r.broker.seen[0];
      const n = r.broker.seen.filter((t) => t - first <= kWindowMs).length;
      const gaps = r.broker.seen.slice(1).map((t, i) => ((t - r.broker.seen[i]) / 1000).toFixed(1));
      // 1, 2, 4 s apart: attempts at about 0, 1, 3 and 7 s (the next at 15).
      check(n >= 3 && n <= 5, `${r.kind}: ${n} connection attempts in ${kWindowMs / 1000} s with backoff 1..8 s ` +
                              `(3..5 expected; gaps ${gaps.join(", ")} s)`);
      const lines = r.proc.log().split("\n").filter((l) => /mqtt: (broker|lost)/.test(l));
      check(lines.length >= 1 && lines.length <= 2,
            `${r.kind}: the failures are logged, at most twice (${lines.length} lines: ${lines[0] || ""})`);
    }
    const dropLine = runs[0].proc.log().split("\n").find((l) => /mqtt: broker/.test(l)) || "";
    check(/closed the connection before accepting it|not reachable/.test(dropLine),
          `accept-close: the log says what happened (${dropLine})`);
  } catch (e) {
    fail(`exception: ${e.stack || e}`);
  }
  for (const p of procs) p.kill("SIGTERM");
  await until(() => procs.every((p) => p.exited !== undefined), 5000);
  for (const r of runs) r.broker.server.close();
  fs.rmSync(dir, { recursive: true, force: true });
  finish();
}

main();
