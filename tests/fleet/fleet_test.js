// The fleet path (proto/MQTT.md) end to end: a real mosquitto on a loopback
// port, three obms on the simulator publishing to it, the published `mqtt`
// client from npm subscribing, and `rcss fleet`. Checks: retained status of
// each robot, events, telemetry decimated to its rate, the last will when a
// robot dies, the broker killed and restarted mid-run (obms keeps its loop
// and its TCP clients, reconnects, and the events of the outage arrive), and
// wrong credentials (a clear error, obms runs on).
// Usage: node fleet_test.js OBMS RCSS REPO_ROOT
"use strict";

const { spawn, execFileSync } = require("child_process");
const interop = require("../support/interop");

const { check, fail, finish, sleep, until, freePort } = interop;
const fs = require("fs");
const os = require("os");
const path = require("path");
let mqtt;
try {
  mqtt = require("mqtt");
} catch (e) {
  console.error(`FAIL the npm packages are missing (${e.message}): run \`npm ci\` in tests/fleet (scripts/test does)`);
  process.exit(1);
}

const [obmsBin, rcssBin, root] = process.argv.slice(2);
const dir = fs.mkdtempSync(path.join(os.tmpdir(), "obms-fleet-"));
fs.chmodSync(dir, 0o755);  // mosquitto started as root reads its files as user mosquitto
const procs = [];

function startBroker(port, extra = "") {
  const conf = path.join(dir, `mosquitto-${port}.conf`);
  fs.writeFileSync(conf, `listener ${port} 127.0.0.1\npersistence false\n${extra || "allow_anonymous true\n"}`);
  const p = spawn("mosquitto", ["-c", conf]);
  let log = "";
  p.stderr.on("data", (d) => (log += d));
  p.log = () => log;
  procs.push(p);
  return p;
}

function startObms(name, brokerPort, extraToml = "") {
  const conf = path.join(dir, `${name}.toml`);
  fs.writeFileSync(conf, `[mqtt]\nenabled = true\nbroker = "127.0.0.1:${brokerPort}"\nname = "${name}"\n` +
                         `telemetry_rate_hz = 5.0\nstatus_interval_s = 1.0\nkeepalive_s = 5.0\nreconnect_min_s = 1.0\nreconnect_max_s = 2.0\n${extraToml}`);
  const p = interop.startObms(obmsBin, ["--config", conf, "--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"),
                                         "--listen", "127.0.0.1:0", "--clock", "real"]);
  p.then((proc) => procs.push(proc), () => {});
  return p;
}

// A TCP client of obms (PROTOCOL.md): counts telemetry, sends requests.
function tcpClient(port, role, name) {
  return new Promise((resolve) => {
    const c = { sock: null, ticks: 0, replies: new Map() };
    const sock = interop.obmsConnection(port, (m) => {
      if (m.type === "welcome") { sock.write('{"type":"subscribe","id":1,"rate_hz":20}\n'); resolve(c); }
      if (m.type === "telemetry") c.ticks += 1;
      if (m.type === "reply" || m.type === "error") c.replies.set(m.id, m);
    });
    c.sock = sock;
    sock.on("error", () => {});
    sock.write(JSON.stringify({ type: "hello", version: 1, role, name }) + "\n");
  });
}
async function request(c, id, body) {
  c.sock.write(JSON.stringify({ ...body, id }) + "\n");
  await until(() => c.replies.has(id), 3000);
  return c.replies.get(id);
}

async function main() {
  const port = await freePort();
  let broker = startBroker(port);
  await sleep(300);
  // The watcher: the published MQTT client, everything under obms/.
  const seen = { status: new Map(), events: [], telemetry: new Map() };
  const sub = mqtt.connect(`mqtt://127.0.0.1:${port}`, { reconnectPeriod: 200 });
  sub.on("connect", () => sub.subscribe("obms/#", { qos: 1 }));
  sub.on("message", (topic, payload) => {
    const [, robot, leaf] = topic.split("/");
    const j = JSON.parse(payload.toString());
    if (leaf === "status") seen.status.set(robot, j);
    if (leaf === "events") seen.events.push({ robot, ...j });
    if (leaf === "telemetry") seen.telemetry.set(robot, (seen.telemetry.get(robot) || 0) + 1);
  });
  sub.on("error", () => {});

  // r1 keeps at most 3 events through an outage (the overflow check below).
  const robots = await Promise.all(["r1", "r2", "r3"].map((n) => startObms(n, port, n === "r1" ? "event_queue = 3\n" : "")));
  const online = () => ["r1", "r2", "r3"].every((n) => seen.status.get(n) && seen.status.get(n).state === "online");
  check(await until(online, 5000), "three robots publish status online (retained)");
  const s1 = seen.status.get("r1");
  check(s1 && s1.mode === "idle" && s1.hal === "sim" && s1.world === "corridor" && "units" in s1 && "operator" in s1,
        `status carries mode, hal, world, units, operator (${JSON.stringify(s1).slice(0, 160)})`);

  // Telemetry: decimated to 5 Hz (the control loop runs at 20).
  const t0 = seen.telemetry.get("r1") || 0;
  await sleep(2000);
  const rate = ((seen.telemetry.get("r1") || 0) - t0) / 2;
  check(rate >= 4.5 && rate <= 5.5, `telemetry at the configured 5 Hz (${rate.toFixed(1)} per s)`);

  // Events: a control client takes and leaves the lease of r1.
  const op = await tcpClient(robots[0].tcp, "control", "alice");
  await sleep(300);
  op.sock.destroy();
  check(await until(() => seen.events.filter((e) => e.robot === "r1" && e.event === "lease").length >= 2, 3000),
        "lease events of r1 arrive on obms/r1/events");
  check(await until(() => seen.status.get("r1").operator === null, 3000), "status follows the lease holder");

  // rcss fleet lists all three.
  const table = execFileSync(rcssBin, ["fleet", "--broker", `127.0.0.1:${port}`]).toString();
  check(["r1", "r2", "r3"].every((n) => new RegExp(`^${n}\\s+online\\s+idle`, "m").test(table)), `rcss fleet lists all three:\n${table}`);
  const json = JSON.parse(execFileSync(rcssBin, ["fleet", "--broker", `127.0.0.1:${port}`, "--json"]).toString());
  check(json.length === 3 && json.every((r) => r.state === "online" && r.seen_ago_s !== null && r.seen_ago_s < 5),
        "rcss fleet --json: three online, seen within the status interval");

  // rcss monitor through the broker: the same telemetry, as NDJSON and as the view.
  const lines = execFileSync(rcssBin, ["monitor", "--broker", `127.0.0.1:${port}`, "--robot", "r2", "--json", "--count", "3"],
                             { timeout: 10000 }).toString().trim().split("\n").map((l) => JSON.parse(l));
  check(lines.length === 3 && lines.every((t) => t.type === "telemetry" && t.robot === "r2" && Array.isArray(t.sonar_m)),
        "rcss monitor --broker --robot r2 --json: its telemetry lines");
  const view = execFileSync(rcssBin, ["monitor", "--broker", `127.0.0.1:${port}`, "--robot", "r2", "--count", "2"], { timeout: 10000 }).toString();
  check(/obms\/r2/.test(view) && /idle/.test(view), "and the live view of r2 from the broker");
  // Issue 27: every sonar was labelled +0 deg; the status now carries the geometry.
  const geometry = seen.status.get("r2").robot;
  check(geometry && JSON.stringify(geometry.sonar_angles_deg) === "[-90,-60,-30,0,30,60,90]" && geometry.sonar_max_m.length === 7,
        `status carries the sonar geometry (${JSON.stringify(geometry)})`);
  check(["-90", "-60", "-30", "+0", "+30", "+60", "+90"].every((a) => view.includes(`${a} deg`)),
        "the broker's view labels the sonars -90..+90 deg like the TCP view");

  // Last will: r3 dies without a goodbye; the broker says it is offline.
  robots[2].kill("SIGKILL");
  // The broker gives up on it after 1.5 x the keepalive (5 s).
  check(await until(() => seen.status.get("r3").state === "offline", 12000) && seen.status.get("r3").reason === "lost",
        "a killed robot's last will marks it offline (reason lost)");
  const table2 = execFileSync(rcssBin, ["fleet", "--broker", `127.0.0.1:${port}`]).toString();
  check(/^r3\s+OFFLINE/m.test(table2), "rcss fleet marks it OFFLINE");

  // The broker goes away mid-run.
  const mon = await tcpClient(robots[0].tcp, "monitor", "watcher");
  broker.kill("SIGTERM");
  await new Promise((r) => broker.on("exit", r));
  const ticksBefore = mon.ticks;
  // Six lease events while the broker is down (granted/disconnected for
  // three operators): the queue keeps the newest 3 and counts 3 lost.
  for (const who of ["bob1", "bob2", "bob3"]) {
    const op2 = await tcpClient(robots[0].tcp, "control", who);
    await sleep(150);
    op2.sock.destroy();
    await sleep(150);
  }
  await sleep(900);
  check(mon.ticks - ticksBefore >= 25, `obms keeps its loop and TCP clients without the broker (${mon.ticks - ticksBefore} telemetry lines in 1.8 s)`);
  const st = await request(mon, 10, { type: "status" });
  check(st && st.result && st.result.mqtt && st.result.mqtt.connected === false && st.result.mqtt.events_queued === 3 &&
        st.result.mqtt.events_overflow === 3,
        `status.mqtt reports the outage, 3 events queued and 3 lost to the bounded queue (${JSON.stringify(st && st.result && st.result.mqtt)})`);
  check(/lost the broker/.test(robots[0].log()), "the loss is logged");
  broker = startBroker(port);
  const got = () => seen.events.filter((e) => e.robot === "r1" && e.event === "lease" && e.operator && /^bob/.test(e.operator.name));
  check(await until(() => got().some((e) => e.operator.name === "bob3"), 8000),
        "after the broker returns, obms reconnects and the events queued meanwhile arrive");
  await sleep(300);
  check(!got().some((e) => e.operator.name === "bob1"), `the oldest were the ones lost (${got().map((e) => e.operator.name).join(",")})`);
  const st2 = await request(mon, 11, { type: "status" });
  check(st2.result.mqtt.connected === true && st2.result.mqtt.connects >= 2 && st2.result.mqtt.events_queued === 0,
        `reconnected (connects ${st2.result.mqtt.connects}), queue empty`);
  check(await until(() => seen.status.get("r1").state === "online", 3000), "and its status is online again");

  // Wrong credentials: a clear error, obms runs on.
  const securePort = await freePort();
  const pw = path.join(dir, "passwd");
  fs.writeFileSync(pw, "");
  execFileSync("mosquitto_passwd", ["-b", pw, "fleet", "right-password"]);
  // The broker's hashed password file: readable by the user mosquitto drops
  // to when started as root.
  fs.chmodSync(pw, 0o644);
  startBroker(securePort, `allow_anonymous false\npassword_file ${pw}\n`);
  await sleep(300);
  const wrong = path.join(dir, "wrong.pw");
  fs.writeFileSync(wrong, "wrong-password\n", { mode: 0o600 });
  const r4 = await startObms("r4", securePort, `username = "fleet"\npassword_file = "${wrong}"\n`);
  const refusedLogged = await until(() => /refused the connection/.test(r4.log()), 6000);
  if (!refusedLogged) console.log(r4.log());
  check(/refused the connection: .*(not authori[sz]ed|Connection Refused)/i.test(r4.log()),
        `wrong credentials: a clear error in the log (${(/mqtt: broker .*refused.*/.exec(r4.log()) || [""])[0]})`);
  const m4 = await tcpClient(r4.tcp, "monitor", "w4");
  const st4 = await request(m4, 12, { type: "status" });
  check(st4.result && st4.result.mode === "idle" && st4.result.mqtt.connected === false && /not authori[sz]ed/.test(st4.result.mqtt.last_error),
        `obms runs on and reports it in status.mqtt.last_error (${st4.result && st4.result.mqtt.last_error})`);
  // A password file others can read is refused at start-up.
  const open = path.join(dir, "open.pw");
  fs.writeFileSync(open, "x\n", { mode: 0o644 });
  fs.chmodSync(open, 0o644);
  let refused = "";
  try { await startObms("r5", securePort, `username = "fleet"\npassword_file = "${open}"\n`); } catch (e) { refused = e.message; }
  check(/readable by group or others/.test(refused), "a password file readable by others is refused");

  // TLS: a broker with a certificate of a test CA; obms verifies it against
  // tls_ca_file, rcss fleet too. A robot that trusts another CA is refused.
  const tlsPort = await freePort();
  const sh = (cmd, args) => execFileSync(cmd, args, { cwd: dir, stdio: "pipe" });
  sh("openssl", ["req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.crt", "-days", "2", "-subj", "/CN=obms-test-ca"]);
  sh("openssl", ["req", "-newkey", "rsa:2048", "-nodes", "-keyout", "server.key", "-out", "server.csr", "-subj", "/CN=127.0.0.1"]);
  fs.writeFileSync(path.join(dir, "ext"), "subjectAltName=IP:127.0.0.1\n");
  sh("openssl", ["x509", "-req", "-in", "server.csr", "-CA", "ca.crt", "-CAkey", "ca.key", "-CAcreateserial", "-out", "server.crt",
                 "-days", "2", "-extfile", "ext"]);
  sh("openssl", ["req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "other.key", "-out", "other.crt", "-days", "2", "-subj", "/CN=other-ca"]);
  fs.chmodSync(path.join(dir, "server.key"), 0o644);  // for the broker's dropped user
  startBroker(tlsPort, `allow_anonymous true\ncafile ${dir}/ca.crt\ncertfile ${dir}/server.crt\nkeyfile ${dir}/server.key\n`);
  await sleep(300);
  const r6 = await startObms("r6", tlsPort, `tls_ca_file = "${dir}/ca.crt"\n`);
  check(await until(() => /mqtt: connected/.test(r6.log()), 5000), "obms connects to a TLS broker it verifies with tls_ca_file");
  const tlsTable = execFileSync(rcssBin, ["fleet", "--broker", `127.0.0.1:${tlsPort}`, "--tls-ca", `${dir}/ca.crt`]).toString();
  check(/^r6\s+online/m.test(tlsTable), "rcss fleet --tls-ca reads it");
  const r7 = await startObms("r7", tlsPort, `tls_ca_file = "${dir}/other.crt"\n`);
  await sleep(2000);
  check(!/mqtt: connected/.test(r7.log()), "a broker certificate from another CA is not accepted");

  // Graceful stop: status offline, reason shutdown.
  robots[1].kill("SIGTERM");
  const bye = await until(() => seen.status.get("r2").state === "offline", 3000) && seen.status.get("r2").reason === "shutdown";
  check(bye, "a robot stopped with SIGTERM says offline (shutdown)");
  if (!bye) console.log(robots[1].log().split("\n").filter((l) => /mqtt|shutting|stopped/.test(l)).join("\n"), JSON.stringify(seen.status.get("r2")));
  for (const c of [mon, m4]) c.sock.destroy();
  sub.end(true);
}

main()
  .catch((e) => fail(e.stack || e))
  .finally(() => {
    for (const p of procs) if (p.exitCode === null) p.kill("SIGKILL");
    fs.rmSync(dir, { recursive: true, force: true });
    finish();
  });
