// The built-in web monitor (GET / on the Foxglove bridge's port) in headless
// Chromium: the page is served by obms alone, renders, and the values it
// shows equal TCP telemetry of the tick it shows. Also renders at a phone's
// size. Usage: node web_test.js OBMS REPO_ROOT [SCREENSHOT.png]
//   (with SCREENSHOT, also writes the desktop screenshot there)
"use strict";

const { execFile } = require("child_process");
const interop = require("../support/interop");

const { check, fail, finish, sleep, until } = interop;
const fs = require("fs");
const http = require("http");
const os = require("os");
const path = require("path");

const [obmsBin, root, shotOut] = process.argv.slice(2);
const chromium = ["chromium", "chromium-browser"].find((c) => {
  try { require("child_process").execFileSync("which", [c], { stdio: "ignore" }); return true; } catch (e) { return false; }
});

// obms on the corridor with the Foxglove bridge, on the given clock.
async function startObms(clock = "real", extra = []) {
  const proc = await interop.startObms(obmsBin, [...extra, "--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"),
                                                 "--listen", "127.0.0.1:0", "--foxglove", "127.0.0.1:0", "--clock", clock,
                                                 "--camera", "sim"],
                                       { foxglove: true });
  return { proc, tcp: proc.tcp, fox: proc.fox };
}

function monitor(port) {
  return new Promise((resolve) => {
    const byTick = new Map();
    const sock = interop.obmsConnection(port, (m) => {
      if (m.type === "welcome") sock.write('{"type":"subscribe","id":1,"rate_hz":1000}\n');
      if (m.type === "reply") resolve({ sock, byTick });
      if (m.type === "telemetry") byTick.set(m.tick, m);
    });
    sock.write('{"type":"hello","version":1,"role":"monitor","name":"web-test"}\n');
  });
}

function run(cmd, args) {
  return new Promise((resolve) => {
    execFile(cmd, args, { maxBuffer: 16 << 20, timeout: 60000 }, (err, stdout, stderr) => resolve({ err, stdout, stderr }));
  });
}

// (A fresh --user-data-dir makes Chromium's first run skip the page's
// WebSocket within the virtual time budget, so the default profile is used.)
const chromeArgs = () => ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--virtual-time-budget=10000"];
const text = (dom, id) => {
  const m = new RegExp(`id="${id}"[^>]*>([^<]*)<`).exec(dom);
  return m ? m[1] : null;
};

// The page's DOM, read live over the DevTools protocol until `ready(dom)`
// or `within_ms` of real time. --dump-dom runs on Chromium's virtual clock,
// which does not wait for WebSocket messages: its budget could run out
// between the socket opening and the bridge's first message, and did in
// CI under load (five tries in a row). Here the page runs in real time and
// is read every 200 ms, so a slow start costs time, not the verdict.
// With `action` (an expression), it is evaluated once in the page when
// `ready` holds, and the DOM read after it is returned.
async function liveDom(url, ready, within_ms = 60000, action = null) {
  const WebSocket = require("ws");
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "obms-web-profile-"));
  const child = require("child_process").spawn(chromium, ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
    "--remote-debugging-port=0", `--user-data-dir=${profile}`, url], { stdio: ["ignore", "ignore", "pipe"] });
  let stderr = "";
  child.stderr.on("data", (d) => (stderr += d));
  const deadline = Date.now() + within_ms;
  let dom = "";
  try {
    // Chromium names its DevTools port on stderr.
    await until(() => /DevTools listening on ws:\/\/127\.0\.0\.1:(\d+)\//.test(stderr), within_ms);
    const port = /DevTools listening on ws:\/\/127\.0\.0\.1:(\d+)\//.exec(stderr)[1];
    const targets = async () => new Promise((resolve) => {
      http.get(`http://127.0.0.1:${port}/json/list`, (res) => {
        let body = "";
        res.on("data", (d) => (body += d));
        res.on("end", () => { try { resolve(JSON.parse(body)); } catch (e) { resolve([]); } });
      }).on("error", () => resolve([]));
    });
    let page = null;
    while (!page && Date.now() < deadline) {
      page = (await targets()).find((t) => t.type === "page" && t.url.startsWith(url));
      if (!page) await sleep(200);
    }
    if (!page) return dom;
    const cdp = new WebSocket(page.webSocketDebuggerUrl);
    await new Promise((resolve, reject) => { cdp.on("open", resolve); cdp.on("error", reject); });
    let next = 1;
    const evaluate = (expression) => new Promise((resolve) => {
      const id = next++;
      const onMessage = (raw) => {
        const m = JSON.parse(raw);
        if (m.id !== id) return;
        cdp.off("message", onMessage);
        resolve(m.result && m.result.result ? m.result.result.value : "");
      };
      cdp.on("message", onMessage);
      cdp.send(JSON.stringify({ id, method: "Runtime.evaluate", params: { expression, returnByValue: true } }));
    });
    while (Date.now() < deadline) {
      dom = (await evaluate("document.documentElement.outerHTML")) || "";
      if (ready(dom)) {
        if (action) {
          await evaluate(action);
          await sleep(200);
          dom = (await evaluate("document.documentElement.outerHTML")) || dom;
        }
        break;
      }
      await sleep(200);
    }
    cdp.close();
    return dom;
  } finally {
    // Its helper processes may still write the profile for a moment after
    // the kill: wait for the exit, then remove it (a leftover in /tmp is no
    // failure of the page).
    const exited = new Promise((resolve) => child.on("exit", resolve));
    child.kill("SIGKILL");
    await Promise.race([exited, sleep(5000)]);
    try {
      fs.rmSync(profile, { recursive: true, force: true, maxRetries: 10, retryDelay: 100 });
    } catch (e) {
      console.log(`note: could not remove ${profile}: ${e.message}`);
    }
  }
}

// An operator turning the robot on the spot with learning on, so the values
// the page shows change every tick (and the network grows). On the spot, not
// up the corridor: Chromium may take tens of seconds to start on a loaded
// machine, and a robot driven straight for that long reaches the corridor's
// end wall and is stopped there, so the page would rightly show it still.
function driver(port) {
  let seq = 0, timer = null;
  const sock = interop.obmsConnection(port, (m) => {
    if (m.type === "welcome") {
      sock.write('{"type":"set_learning","id":1,"on":true}\n{"type":"set_mode","id":2,"mode":"teleop"}\n');
    }
    if (m.type === "reply" && m.id === 2 && !timer) {
      timer = setInterval(() => {
        seq += 1;
        const v = seq === 1 ? 0 : 2.5;  // neutral first (PROTOCOL.md: a mode change wants it)
        sock.write(JSON.stringify({ type: "drive", seq, left: v, right: -v }) + "\n");
      }, 100);
    }
  });
  sock.on("error", () => {});
  sock.write('{"type":"hello","version":1,"role":"control","name":"web-test-driver"}\n');
  return { stop: () => { clearInterval(timer); sock.destroy(); } };
}

// A robot whose clock is paused (lock-step clock, free run "pause", nobody
// stepping) sends no telemetry at all: the page, connected, must not claim
// to be live, and shows no tick.
async function withoutTelemetry() {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "obms-web-paused-"));
  const config = path.join(dir, "paused.toml");
  fs.writeFileSync(config, '[control]\nlockstep_free_run = "pause"\n');
  const { proc, fox } = await startObms("lockstep", ["--config", config]);
  try {
    // Connected (up to three tries for the socket to open within the
    // budget), never live, no tick.
    const shown = [];
    let ticked = false;
    for (let i = 0; i < 3 && !shown.includes("connected, waiting for telemetry"); i += 1) {
      const dom = (await run(chromium, [...chromeArgs(), "--dump-dom", `http://127.0.0.1:${fox}/`])).stdout;
      shown.push(text(dom, "link"));
      ticked = ticked || /data-tick=/.test(dom);
    }
    check(shown.includes("connected, waiting for telemetry") && !shown.includes("live") && !ticked,
          `without telemetry the page says it is connected and waiting, never live, and shows no tick (${JSON.stringify(shown)})`);
  } finally {
    proc.kill("SIGTERM");
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

// Beyond loopback the bridge (no authentication) offers no e-stop: its
// serverInfo does not, and an obms.estop is refused with a status naming
// why; the robot is not stopped.
async function beyondLoopback() {
  const WebSocket = require("ws");
  const proc = await interop.startObms(obmsBin, ["--hal", "sim", "--world", path.join(root, "etc/worlds/corridor.json"),
                                                 "--listen", "127.0.0.1:0", "--foxglove", "0.0.0.0:0"], { foxglove: true });
  try {
    const ws = new WebSocket(`ws://127.0.0.1:${proc.fox}/`, ["foxglove.websocket.v1"]);
    const texts = [];
    ws.on("message", (data, binary) => { if (!binary) texts.push(JSON.parse(data.toString())); });
    await new Promise((resolve, reject) => { ws.on("open", resolve); ws.on("error", reject); });
    await until(() => texts.some((m) => m.op === "serverInfo"), 5000);
    const info = texts.find((m) => m.op === "serverInfo");
    check(info && !(info.metadata && "obms.estop" in info.metadata), "beyond loopback serverInfo offers no e-stop");
    ws.send(JSON.stringify({ op: "obms.estop" }));
    await until(() => texts.some((m) => m.op === "status"), 5000);
    const status = texts.find((m) => m.op === "status");
    check(status && status.level === 2 && /not offered/.test(status.message) && /loopback/.test(status.message),
          `and obms.estop is refused, saying why (${status && status.message})`);
    const mode = await new Promise((resolve) => {
      const sock = interop.obmsConnection(proc.tcp, (m) => {
        if (m.type === "welcome") sock.write('{"type":"status","id":1}\n');
        if (m.type === "reply" && m.id === 1) { resolve(m.result.mode); sock.destroy(); }
      });
      sock.write('{"type":"hello","version":1,"role":"monitor","name":"web-test-status"}\n');
    });
    check(mode !== "estop", `the robot was not stopped (mode ${mode})`);
    ws.close();
  } catch (e) {
    fail(e.stack || e);
  } finally {
    proc.kill("SIGTERM");
  }
}

async function main() {
  if (!chromium) {
    console.log("FAIL chromium is not installed (scripts/test installs Debian's chromium)");
    process.exit(1);
  }
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "obms-web-"));
  const obms = await startObms();
  try {
    const mon = await monitor(obms.tcp);
    const page = await new Promise((resolve) => {
      http.get(`http://127.0.0.1:${obms.fox}/`, (res) => {
        let body = "";
        res.on("data", (d) => (body += d));
        res.on("end", () => resolve({ type: res.headers["content-type"], body }));
      });
    });
    check(/text\/html/.test(page.type) && page.body.includes("<title>obms monitor</title>"), "GET / serves the monitor page (text/html)");
    check(!/<script[^>]+src=|<link[^>]+href=["']?https?:/.test(page.body), "the page loads nothing from elsewhere (no CDN, no external script)");

    const drive = driver(obms.tcp);
    await sleep(2500);
    const url = `http://127.0.0.1:${obms.fox}/`;
    // Read live (liveDom), until the page shows a tick; what it showed last
    // is printed if it never does.
    // Once it is live, the e-stop button is pressed (issue 29): the bridge is
    // on loopback, so it is offered.
    const estopButton = (d) => (/<button[^>]*id="estop-button"[^>]*>/.exec(d) || [""])[0];
    // The values are checked as the page showed them before the press.
    let before = "";
    const after = await liveDom(url, (d) => {
      const ok = /data-tick="(\d+)"/.test(d) && text(d, "link") === "live" && /data-decoded="/.test(d);
      if (ok) before = d;
      return ok;
    }, 60000, 'document.getElementById("estop-button").click()');
    const dom = before || after;
    const shownBeforeClick = estopButton(before);
    const tickShown = /data-tick="(\d+)"/.exec(dom);
    check(tickShown !== null, `the page shows live telemetry (tick ${tickShown && tickShown[1]}; the page said: ${JSON.stringify(text(dom, "link"))})`);
    // The bridge runs on its own thread: the page may show a tick a moment
    // before the TCP monitor's line for it has been read here.
    if (tickShown) await until(() => mon.byTick.has(Number(tickShown[1])), 2000);
    const t = tickShown && mon.byTick.get(Number(tickShown[1]));
    check(Boolean(t), "that tick is one TCP telemetry also carried");
    if (t) {
      const f = (v, d = 2) => Number(v).toFixed(d);
      check(text(dom, "mode") === t.mode, `mode shown ${text(dom, "mode")} = telemetry ${t.mode}`);
      check(text(dom, "tick") === String(t.tick), "tick shown = telemetry");
      check(text(dom, "units") === String(t.units), `units shown ${text(dom, "units")} = telemetry ${t.units}`);
      check(text(dom, "sonar") === t.sonar_m.map((r) => f(r)).join(" "), `sonar shown "${text(dom, "sonar")}" = telemetry`);
      check(text(dom, "pose") === `${f(t.pose.x)}, ${f(t.pose.y)} m, ${f(t.pose.heading_deg, 1)} deg`, `pose shown "${text(dom, "pose")}" = telemetry`);
      check(text(dom, "cmd-left") === f(t.wheel_cmd_rad_s[0]) && text(dom, "meas-right") === f(t.wheel_meas_rad_s[1]),
            "wheel speeds shown = telemetry");
      check(text(dom, "estop") === (t.estop ? "STOPPED" : "no") && text(dom, "operator") === `web-test-driver (client ${t.operator.client_id})`,
            `estop and lease holder shown (${text(dom, "operator")})`);
      check(t.mode === "teleop" && t.wheel_meas_rad_s[0] > 0.5 && t.units > 0, `the robot was moving and learning then (mode ${t.mode}, left wheel ${t.wheel_meas_rad_s[0]} rad/s, units ${t.units})`);
      check(text(dom, "learning") === (t.learning ? "on" : "off"), "learning flag shown");
      const b = t.battery;
      check(b && text(dom, "battery").startsWith(`${f(b.charge * 100, 0)} %, ${f(b.voltage_v)} V`) && text(dom, "battery").endsWith(b.level),
            `battery shown "${text(dom, "battery")}" = telemetry ${b && JSON.stringify([b.charge, b.voltage_v, b.level])}`);
    }
    check(text(dom, "link") === "live", "the page says it is live");
    check(shownBeforeClick !== "" && !/\shidden/.test(shownBeforeClick),
          `on loopback the page shows the e-stop button (${shownBeforeClick})`);
    check(/data-sent="1"/.test(estopButton(after)), `pressing it sent obms.estop (${estopButton(after)})`);
    const stopped = await until(() => [...mon.byTick.values()].some((m) => m.mode === "estop" && m.estop), 5000);
    check(stopped, "and the robot stopped: TCP telemetry shows mode estop");
    // The camera next to the map: the image element holds a JPEG frame of
    // /obms/camera (base64 of FF D8 FF begins "/9j/") that Chromium decoded.
    const img = /<img[^>]*id="camera"[^>]*>/.exec(dom);
    const attr = (name) => (img && new RegExp(`${name}="([^"]*)"`).exec(img[0]) || [])[1];
    check(img && (attr("src") || "").startsWith("data:image/jpeg;base64,/9j/") && Number(attr("data-frames")) >= 1,
          `the page's camera image holds a JPEG frame (${attr("data-frames")} frames shown)`);
    check(attr("data-decoded") === "320x240", `and Chromium decoded it as 320x240 (${attr("data-decoded")})`);

    const desktop = path.join(dir, "desktop.png"), phone = path.join(dir, "phone.png");
    await run(chromium, [...chromeArgs(), "--window-size=1200,800", `--screenshot=${desktop}`, url]);
    await run(chromium, [...chromeArgs(), "--window-size=390,844", `--screenshot=${phone}`, url]);
    const png = (f) => fs.existsSync(f) && fs.readFileSync(f).subarray(1, 4).toString() === "PNG" && fs.statSync(f).size > 5000;
    check(png(desktop), "it renders at 1200 x 800 (screenshot)");
    check(png(phone), "and at a phone's 390 x 844");
    if (shotOut && png(desktop)) fs.copyFileSync(desktop, shotOut);
    drive.stop();
    mon.sock.destroy();
  } catch (e) {
    fail(e.stack || e);
  } finally {
    obms.proc.kill("SIGTERM");
    fs.rmSync(dir, { recursive: true, force: true });
  }
  await withoutTelemetry();
  await beyondLoopback();
  finish();
}

main();
