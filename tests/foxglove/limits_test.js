// What one Foxglove watcher can do to obms (issue 27, proto/FOXGLOVE.md
// "Limits"), against a real obms on the simulator over real sockets:
//   - subscriptions beyond [foxglove] max_subscriptions_per_op and
//     max_subscriptions are refused with a status naming the key, and only
//     the accepted ones get data;
//   - a flood of subscriptions from 60 WebSocket clients that never read
//     does not stop the TCP server: an operator driving at 20 Hz gets its
//     replies and a TCP monitor its telemetry (generous bounds, not timing);
//   - silent WebSocket clients are dropped after idle_timeout_s, a client
//     that answers pings is kept, and the page (GET /) is served while every
//     WebSocket slot is taken (an upgrade beyond them gets 503).
// Usage: node limits_test.js OBMS_BINARY REPO_ROOT
"use strict";

const interop = require("../support/interop");

const { check, fail, finish, sleep, until } = interop;
const fs = require("fs");
const http = require("http");
const net = require("net");
const os = require("os");
const path = require("path");
let WebSocket;
try {
  WebSocket = require("ws");
} catch (e) {
  console.error(`FAIL the npm packages are missing (${e.message}): run \`npm ci\` in tests/foxglove (scripts/test does)`);
  process.exit(1);
}

const [obmsBin, root] = process.argv.slice(2);
if (!obmsBin || !root) {
  console.error("usage: node limits_test.js OBMS_BINARY REPO_ROOT");
  process.exit(2);
}
const dir = fs.mkdtempSync(path.join(os.tmpdir(), "obms-fox-limits-"));

async function startObms(toml) {
  const conf = path.join(dir, `obms-${Date.now()}.toml`);
  fs.writeFileSync(conf, toml);
  return interop.startObms(obmsBin, [
    "--config", conf, "--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"),
    "--listen", "127.0.0.1:0", "--foxglove", "127.0.0.1:0", "--clock", "real", "--log-level", "info",
  ], { foxglove: true });
}

async function stopObms(proc) {
  proc.kill("SIGTERM");
  await until(() => proc.exited !== undefined, 5000);
}

// A WebSocket client of the bridge that keeps every text frame and counts
// the binary frames per subscription id.
function wsClient(port) {
  const ws = new WebSocket(`ws://127.0.0.1:${port}/`, ["foxglove.websocket.v1"]);
  const rec = { ws, texts: [], data: new Map(), closed: null, refusedStatus: null };
  rec.open = new Promise((resolve) => {
    ws.on("open", () => resolve(true));
    ws.on("unexpected-response", (req, res) => { rec.refusedStatus = res.statusCode; resolve(false); });
    ws.on("error", () => resolve(false));
  });
  ws.on("message", (d, binary) => {
    if (!binary) {
      rec.texts.push(JSON.parse(d.toString()));
      return;
    }
    const sub = d.readUInt32LE(1);
    rec.data.set(sub, (rec.data.get(sub) || 0) + 1);
  });
  ws.on("close", (code) => { rec.closed = code; });
  rec.statuses = () => rec.texts.filter((t) => t.op === "status");
  rec.subscribe = (list) => ws.send(JSON.stringify({ op: "subscribe", subscriptions: list }));
  return rec;
}

const subs = (first, n, channelId = 1) => Array.from({ length: n }, (_, i) => ({ id: first + i, channelId }));

function httpGet(port) {
  return new Promise((resolve) => {
    const req = http.get({ host: "127.0.0.1", port, path: "/", agent: false }, (res) => {
      let body = "";
      res.on("data", (d) => { body += d; });
      res.on("end", () => resolve({ status: res.statusCode, body }));
    });
    req.on("error", (e) => resolve({ status: 0, error: e.message }));
    req.setTimeout(5000, () => { req.destroy(); resolve({ status: 0, error: "timeout" }); });
  });
}

// A WebSocket upgrade by hand, then silence: no frame, no pong, ever.
function silentUpgrade(port) {
  return new Promise((resolve) => {
    const s = net.connect(port, "127.0.0.1");
    const rec = { sock: s, upgraded: false, closed: false };
    let head = "";
    s.on("data", (d) => {
      if (!rec.upgraded) {
        head += d.toString("latin1");
        if (head.includes("\r\n\r\n")) {
          rec.upgraded = / 101 /.test(head.split("\r\n")[0]);
          resolve(rec);
        }
      }
    });
    s.on("close", () => { rec.closed = true; resolve(rec); });
    s.on("error", () => {});
    s.write("GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n" +
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
            "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n");
  });
}

// An operator (control, teleop) sending `drive` with an id at 20 Hz and a
// monitor counting telemetry, for `ms`; returns the counts.
async function operatorRun(port, ms) {
  const out = { sent: 0, replies: 0, errors: 0, telemetry: 0 };
  let ready;
  const readyP = new Promise((r) => { ready = r; });
  let measuring = false;
  const op = interop.obmsConnection(port, (m) => {
    if (m.type === "welcome") op.write('{"type":"set_mode","id":1,"mode":"teleop"}\n');
    else if (m.type === "reply" && m.id === 1) ready();
    else if (m.type === "reply" && m.id >= 100 && measuring) out.replies += 1;
    else if (m.type === "error" && m.id >= 100 && measuring) out.errors += 1;
  });
  op.on("error", () => {});
  op.write(JSON.stringify({ type: "hello", version: 1, role: "control", name: "limits-operator" }) + "\n");
  const mon = interop.obmsConnection(port, (m) => {
    if (m.type === "welcome") mon.write('{"type":"subscribe","id":1,"rate_hz":20}\n');
    else if (m.type === "telemetry" && measuring) out.telemetry += 1;
  });
  mon.on("error", () => {});
  mon.write(JSON.stringify({ type: "hello", version: 1, role: "monitor", name: "limits-monitor" }) + "\n");
  await Promise.race([readyP, sleep(10000)]);
  let seq = 1;
  let id = 100;
  const timer = setInterval(() => {
    const v = seq <= 3 ? 0 : 0.3;  // neutral first (PROTOCOL.md section 6)
    const msg = { type: "drive", seq, left: v, right: v };
    if (measuring) { msg.id = id; id += 1; out.sent += 1; }
    seq += 1;
    op.write(JSON.stringify(msg) + "\n");
  }, 50);
  await sleep(500);
  measuring = true;
  await sleep(ms);
  clearInterval(timer);
  await sleep(1000);  // replies on their way are still counted
  measuring = false;
  out.seconds = ms / 1000;
  op.destroy();
  mon.destroy();
  return out;
}

async function limitsAndFlood() {
  // The defaults (256 per op, 256 per connection, 64 clients).
  const obms = await startObms("[foxglove]\nenabled = true\n");
  try {
    // ---- the caps ----
    const c = wsClient(obms.fox);
    check(await c.open, "a Foxglove client connects");
    await until(() => c.texts.some((t) => t.op === "advertise"), 5000);
    c.subscribe(subs(0, 257));
    await until(() => c.statuses().length >= 1, 3000);
    const perOp = c.statuses().find((s) => /too many subscriptions in one operation/.test(s.message));
    check(perOp && perOp.level === 2 && /at most 256 \(\[foxglove\] max_subscriptions_per_op\), got 257; none taken/.test(perOp.message),
          `a subscribe of 257 entries is refused whole, naming max_subscriptions_per_op (${perOp && perOp.message})`);
    await sleep(300);
    check(c.data.size === 0, `... and none of them gets data (${c.data.size} subscriptions got some)`);
    c.subscribe(subs(1000, 200));
    c.subscribe(subs(2000, 200));
    await until(() => c.statuses().length >= 2, 3000);
    const perConn = c.statuses().find((s) => /too many subscriptions: at most/.test(s.message));
    check(perConn && perConn.level === 2 &&
          /at most 256 per connection \(\[foxglove\] max_subscriptions\); 144 of this operation refused/.test(perConn.message),
          `subscriptions beyond 256 on a connection are refused, naming max_subscriptions (${perConn && perConn.message})`);
    await sleep(1500);
    const got = [...c.data.keys()];
    check(got.length > 0 && got.every((id) => (id >= 1000 && id < 1200) || (id >= 2000 && id < 2056)),
          `only accepted subscriptions get data (${got.length} ids, ${got.filter((id) => id >= 2056 && id < 2200).length} refused ones among them)`);
    const limited = c.statuses().find((s) => /^message data limited: at most 64 messages and 262144 bytes per tick/.test(s.message));
    check(limited && limited.level === 1,
          `256 subscriptions of one channel meet the per-tick limit, told once (${limited && limited.message})`);
    check(c.statuses().filter((s) => /^message data limited/.test(s.message)).length === 1, "the per-tick limit is told once");
    c.ws.terminate();

    // ---- the flood: 60 clients x 10,000 subscriptions, never reading ----
    const baseline = await operatorRun(obms.tcp, 4000);
    check(baseline.sent >= 40 && baseline.replies >= 0.9 * baseline.sent,
          `unloaded: the operator gets its drive replies (${baseline.replies}/${baseline.sent})`);
    const flood = [];
    for (let i = 0; i < 60; i += 1) flood.push(wsClient(obms.fox));
    const opened = await Promise.all(flood.map((f) => f.open));
    check(opened.every(Boolean), `60 flooding WebSocket clients connected (${opened.filter(Boolean).length})`);
    for (const f of flood) {
      // In ops of 250 (each under max_message_bytes), over all channels.
      for (let first = 0; first < 10000; first += 250) {
        f.subscribe(Array.from({ length: 250 }, (_, i) => ({ id: first + i, channelId: 1 + ((first + i) % 8) })));
      }
      f.ws._socket.pause();  // never reads again
    }
    const loaded = await operatorRun(obms.tcp, 6000);
    check(loaded.replies >= 0.9 * loaded.sent && loaded.sent >= 60,
          `under the flood the operator still gets its drive replies (${loaded.replies}/${loaded.sent}, ${loaded.errors} errors)`);
    check(loaded.telemetry >= 0.7 * 20 * loaded.seconds,
          `under the flood the TCP monitor still gets telemetry (${loaded.telemetry} lines in ${loaded.seconds} s at 20 Hz)`);
    for (const f of flood) f.ws.terminate();
  } finally {
    await stopObms(obms);
  }
}

async function idleAndPage() {
  const obms = await startObms("[foxglove]\nenabled = true\nmax_clients = 4\nidle_timeout_s = 1.0\n");
  try {
    const reader = wsClient(obms.fox);  // answers pings (ws does), reads everything
    check(await reader.open, "a reading client connects");
    reader.subscribe([{ id: 1, channelId: 1 }]);
    const silent = [];
    for (let i = 0; i < 3; i += 1) silent.push(await silentUpgrade(obms.fox));
    check(silent.every((s) => s.upgraded), `three silent WebSocket upgrades take the other slots (${silent.filter((s) => s.upgraded).length})`);
    const page = await httpGet(obms.fox);
    check(page.status === 200 && /<html/i.test(page.body),
          `GET / is served while every WebSocket slot is taken (${page.status} ${page.error || ""})`);
    const extra = wsClient(obms.fox);
    await extra.open;
    check(extra.refusedStatus === 503, `an upgrade beyond max_clients is refused with 503 (got ${extra.refusedStatus})`);
    const dropped = await until(() => silent.every((s) => s.closed), 6000);
    check(dropped, `silent clients are closed after idle_timeout_s (${silent.filter((s) => s.closed).length}/3 closed)`);
    const n0 = reader.data.get(1) || 0;
    await sleep(1000);
    check(reader.closed === null && (reader.data.get(1) || 0) > n0,
          `a client that answers pings is kept and still receives (${(reader.data.get(1) || 0) - n0} messages in 1 s)`);
    const again = wsClient(obms.fox);
    check(await again.open, "the freed slots take new clients");
    again.ws.terminate();
    reader.ws.terminate();
    check(/no answer to a ping for 1 s \(\[foxglove\] idle_timeout_s\), closed/.test(obms.log()), "the drop is logged, naming the key");
  } finally {
    await stopObms(obms);
  }
}

async function main() {
  try {
    await limitsAndFlood();
    await idleAndPage();
  } catch (e) {
    fail(`exception: ${e.stack || e}`);
  }
  fs.rmSync(dir, { recursive: true, force: true });
  finish();
}

main();
