// Shared by the node interop tests (tests/foxglove, tests/fleet): the
// ok/FAIL report, waits, a free loopback port, starting a real obms whose
// ports are read from its log, and a connection to its TCP protocol. Plain
// node: no npm package needed.
"use strict";

const net = require("net");
const { spawn } = require("child_process");

let failures = 0;
/** Reports one check ("ok" or "FAIL" and what it checks), counting failures. */
function check(cond, what) {
  console.log(`${cond ? "ok  " : "FAIL"} ${what}`);
  if (!cond) failures += 1;
}
/** Counts a failure that is not a check (an exception). */
function fail(what) {
  failures += 1;
  console.log(`FAIL ${what}`);
}
/** The final line and the exit status: 0 when every check passed. */
function finish() {
  console.log(failures === 0 ? "all checks passed" : `${failures} check(s) failed`);
  process.exit(failures === 0 ? 0 : 1);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
/** Polls `cond` every `step` ms for up to `ms`; its last value. */
async function until(cond, ms, step = 50) {
  const end = Date.now() + ms;
  while (Date.now() < end) {
    if (cond()) return true;
    await sleep(step);
  }
  return cond();
}
/** A TCP port free on loopback now. */
function freePort() {
  return new Promise((resolve) => {
    const s = net.createServer().listen(0, "127.0.0.1", () => {
      const p = s.address().port;
      s.close(() => resolve(p));
    });
  });
}
/**
 * Starts obms with `args` and resolves once its log names the TCP port (and,
 * with `foxglove`, the bridge's): the process, with `tcp`, `fox` and `log()`.
 * Rejects with the log when obms exits first.
 */
function startObms(bin, args, { foxglove = false } = {}) {
  return new Promise((resolve, reject) => {
    const proc = spawn(bin, args);
    let log = "";
    proc.log = () => log;
    const on = (d) => {
      log += d;
      const t = /obms serving on [^:]+:(\d+)/.exec(log);
      const f = /foxglove bridge on ws:\/\/[^:]+:(\d+)/.exec(log);
      if (t) proc.tcp = Number(t[1]);
      if (f) proc.fox = Number(f[1]);
      if (proc.tcp && (!foxglove || proc.fox) && !proc.ready) {
        proc.ready = true;
        resolve(proc);
      }
    };
    proc.stdout.on("data", on);
    proc.stderr.on("data", on);
    proc.on("exit", (code) => {
      proc.exited = code;
      if (!proc.ready) reject(new Error(`obms exited (${code}) before serving:\n${log}`));
    });
  });
}

/**
 * A connection to obms's TCP port (PROTOCOL.md: one JSON object per line):
 * splits the stream into lines, skips blank ones, and calls
 * `onMessage(message, sock)` with each parsed object. Returns the socket;
 * the caller writes hello and handles errors.
 */
function obmsConnection(port, onMessage) {
  const sock = net.connect(port, "127.0.0.1");
  let buf = "";
  sock.on("data", (d) => {
    buf += d.toString();
    let nl;
    while ((nl = buf.indexOf("\n")) >= 0) {
      const line = buf.slice(0, nl);
      buf = buf.slice(nl + 1);
      if (line.trim()) onMessage(JSON.parse(line), sock);
    }
  });
  return sock;
}

module.exports = { check, fail, finish, sleep, until, freePort, startObms, obmsConnection };
