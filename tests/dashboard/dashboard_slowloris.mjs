// The dashboard under abuse (run by ctest as dashboard.slowloris): real hotfired and
// hotfire-dashboard on loopback, a run replayed live, and from other loopback addresses (any of
// 127/8 is loopback on Linux, so each abuser has an address of its own):
//   - 127.0.0.2 opens 100 idle TCP connections and opens a new one whenever one is closed;
//   - 127.0.0.3 opens 40 slow-loris connections, each sending a request line and then one header
//     byte every 300 ms, never finishing its headers;
//   - 127.0.0.4 logs in as a viewer and opens 12 live views (SSE) of the run.
// Before the limits, 40 idle connections held every worker (max_sse_clients + 8) and 32 live
// views of one viewer left none for the page. Checked: a real browser (chromium, from 127.0.0.1)
// still loads the page, logs in and sees the run's data advance, within a generous bound; of each
// abuser's connections, those over --max_connections_per_address (16) were answered 429 and
// closed at once, the rest closed by the server after --request_timeout_s (counted here, not
// timed); the viewer got exactly --max_sse_per_address (8) live views and a 429 naming that flag
// for the others, and /api/me says so; once the abusers stop, their addresses load the page again
// and no live view is counted (nothing leaked); the dashboard is still running.
//
// Usage: node dashboard_slowloris.mjs <source dir> <hotfired> <hotfire> <hotfire-dashboard>
import { spawn } from 'node:child_process';
import http from 'node:http';
import net from 'node:net';
import path from 'node:path';

import { chromium } from 'playwright-core';

import { exampleTokens, makeHarness, request, running } from './harness.mjs';

const [source, hotfiredBin, hotfireBin, dashboardBin] = process.argv.slice(2);
if (!dashboardBin) { console.error('usage: node dashboard_slowloris.mjs SOURCE HOTFIRED HOTFIRE DASHBOARD'); process.exit(2); }
const { tmp, check, start, waitForFile, run } = makeHarness('hotfire-dashboard-slowloris-');
const tokens = exampleTokens(source);

const PER_ADDRESS = 16;       // --max_connections_per_address (the default)
const SSE_PER_ADDRESS = 8;    // --max_sse_per_address (the default)
const REQUEST_TIMEOUT_S = 3;  // --request_timeout_s, shorter than the default 10 to keep the test short

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// One abusive connection from `localAddress`: what the server answered and whether it closed it.
function abuse(port, localAddress, { trickle = false } = {}) {
  const c = { answer: '', closedByServer: false, ended: false, socket: null, timer: null };
  c.done = new Promise((resolve) => {
    const s = net.connect({ host: '127.0.0.1', port, localAddress });
    c.socket = s;
    s.on('data', (d) => { c.answer += d; });
    s.on('error', () => {});
    s.on('connect', () => {
      if (!trickle) return;
      s.write('GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ');
      c.timer = setInterval(() => { if (!s.destroyed) s.write('a'); }, 300);
    });
    s.on('end', () => { c.closedByServer = true; });
    s.on('close', () => { clearInterval(c.timer); c.ended = true; resolve(); });
  });
  return c;
}

// Idle connections that come back: each one closed is opened again until stop().
function flood(port, localAddress, n, options) {
  const first = [];
  let stopped = false, reopened = 0;
  const live = new Set();
  const open = (initial) => {
    const c = abuse(port, localAddress, options);
    if (initial) first.push(c);
    live.add(c);
    c.done.then(() => { live.delete(c); if (!stopped) { reopened++; open(false); } });
  };
  for (let i = 0; i < n; i++) open(true);
  return {
    first,
    reopened: () => reopened,
    stop: () => { stopped = true; for (const c of live) c.socket.destroy(); },
  };
}

async function main() {
  const hotfired = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=', `--port_file=${tmp}/hotfired.port`,
    `--tenants=${path.join(source, 'deploy/tenants.example.json')}`, '--replay_buffer_samples=100000',
    '--drain_timeout_s=1'], 'hotfired');
  const grpcPort = await waitForFile(`${tmp}/hotfired.port`, hotfired, 'hotfired');
  const dashboard = start(dashboardBin, ['--listen=127.0.0.1:0', `--port_file=${tmp}/dashboard.port`,
    `--hotfired=127.0.0.1:${grpcPort}`, `--request_timeout_s=${REQUEST_TIMEOUT_S}`], 'dashboard');
  const port = Number(await waitForFile(`${tmp}/dashboard.port`, dashboard, 'dashboard'));
  const url = `http://127.0.0.1:${port}/`;

  // A live run: the reference run (60 s) replayed in real time, left open.
  const runId = `slowloris-${Date.now()}`;
  const replay = spawn(hotfireBin, ['replay', '--server', `127.0.0.1:${grpcPort}`, '--token', tokens['mascotte/writer'],
    '--recording', path.join(source, 'tests/data/reference_run/recording.csv'),
    '--config', path.join(source, 'configs/reference_run.json'), '--run_id', runId, '--speed', '1',
    '--progress', 'never', '--close=false', '--bench', 'mascotte'], { stdio: 'ignore' });

  // The abusers.
  const idle = flood(port, '127.0.0.2', 100);
  const slow = flood(port, '127.0.0.3', 40, { trickle: true });

  const viewer = { localAddress: '127.0.0.4', host: '127.0.0.1', port };
  const body = JSON.stringify({ token: tokens['mascotte/viewer'] });
  const login = await request(http, { ...viewer, path: '/api/login', method: 'POST',
    headers: { 'Content-Type': 'application/json', 'X-Hotfire-Dashboard': '1', 'Content-Length': Buffer.byteLength(body) } }, body);
  check('the SSE hog logs in while the floods run', login.status === 200, `status ${login.status}: ${login.body}`);
  const cookie = String(login.headers['set-cookie'] || '').split(';')[0];
  let sessionId = null;
  for (let i = 0; i < 100 && !sessionId; i++) {
    const list = await request(http, { ...viewer, path: '/api/sessions?closed=0', headers: { Cookie: cookie } });
    const found = list.status === 200 && JSON.parse(list.body).sessions.find((s) => s.run_id === runId);
    if (found) sessionId = found.session_id; else await sleep(200);
  }
  check('the replayed run is listed', sessionId !== null);
  const streams = await Promise.all(Array.from({ length: 12 }, () => new Promise((resolve) => {
    const req = http.get({ ...viewer, path: `/api/watch?backend=0&session=${encodeURIComponent(sessionId)}`,
      headers: { Cookie: cookie } }, (res) => {
      const s = { status: res.statusCode, headers: res.headers, body: '', req };
      res.on('data', (d) => { if (s.body.length < 4096) s.body += d; if (s.status === 200) resolve(s); });
      res.on('end', () => resolve(s));
    });
    req.on('error', (e) => resolve({ status: 0, body: String(e), req }));
  })));
  const held = streams.filter((s) => s.status === 200).length;
  const refused = streams.filter((s) => s.status === 429);
  check(`one address gets exactly ${SSE_PER_ADDRESS} live views`, held === SSE_PER_ADDRESS,
    `statuses ${streams.map((s) => s.status).join(',')}`);
  check('the other live views are refused 429 naming --max_sse_per_address, with Retry-After',
    refused.length === 12 - SSE_PER_ADDRESS && refused.every((s) => /--max_sse_per_address/.test(s.body) && s.headers['retry-after']),
    refused.map((s) => s.body).join(' | '));
  const me = await request(http, { ...viewer, path: '/api/me', headers: { Cookie: cookie } });
  const views = me.status === 200 ? JSON.parse(me.body).live_views : null;
  check('/api/me tells the page how many live views its address holds and may hold',
    views && views.yours === SSE_PER_ADDRESS && views.per_address === SSE_PER_ADDRESS && views.limit === 32, me.body);

  // A real browser, from 127.0.0.1, while all of that holds.
  const context = await chromium.launchPersistentContext(path.join(tmp, 'chromium-profile'), {
    executablePath: '/usr/bin/chromium', headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1366, height: 900 },
  });
  try {
    const page = context.pages()[0] || await context.newPage();
    await page.goto(url, { timeout: 30000 });
    await page.waitForSelector('#login:not([hidden])', { timeout: 30000 });
    check('the browser loads the page during the floods', true);
    await page.fill('#token', tokens['mascotte/viewer']);
    await page.click('#login-form button[type=submit]');
    await page.waitForSelector('#app:not([hidden])', { timeout: 30000 });
    // The page follows the newest live run by itself; its data must advance.
    await page.waitForFunction(() => { const r = window.hotfireDashboard.run(); return r && r.lastT > 0; }, null, { timeout: 45000 });
    const t1 = await page.evaluate(() => window.hotfireDashboard.run().lastT);
    await page.waitForFunction((t) => window.hotfireDashboard.run().lastT > t + 1, t1, { timeout: 45000 });
    check('the browser sees the run\'s live data advance during the floods', true);
  } finally {
    await context.close();
  }

  // The first batch of each flood: the connections over the per-address limit were answered and
  // closed at once; the others were closed by the server once their request time ran out (they
  // never finished a request). All of it has happened by now, well past the request timeout.
  for (const [name, f, n] of [['idle', idle, 100], ['slow-loris', slow, 40]]) {
    await Promise.race([Promise.all(f.first.map((c) => c.done)), sleep(4 * REQUEST_TIMEOUT_S * 1000)]);
    const answered = f.first.filter((c) => c.answer.startsWith('HTTP/1.1 429') && c.answer.includes('--max_connections_per_address'));
    const closed = f.first.filter((c) => c.closedByServer);
    check(`${name}: ${n - PER_ADDRESS} of ${n} connections over the per-address limit answered 429`,
      answered.length === n - PER_ADDRESS, `${answered.length} answered`);
    check(`${name}: all ${n} closed by the server (the ${PER_ADDRESS} admitted after the request timeout)`,
      closed.length === n, `${closed.length} closed; reopened ${f.reopened()}`);
    console.log(`# ${name}: ${answered.length} refused at once, ${closed.length - answered.length} cut after the request timeout, ${f.reopened()} reopened meanwhile`);
  }
  idle.stop();
  slow.stop();
  for (const s of streams) s.req.destroy();

  // Every connection and live view is released when it ends: the flooding addresses may load
  // the page again, and no live view is held (the browser's closed with it; a count that leaked
  // would lock an address out).
  const again = async (localAddress, pathName, headers = {}) => {
    let r = null;
    for (let i = 0; i < 50; i++) {
      r = await request(http, { host: '127.0.0.1', port, localAddress, path: pathName, headers }).catch(() => null);
      if (r && r.status === 200 && (pathName !== "/api/me" || JSON.parse(r.body).live_views.all === 0)) return r;
      await sleep(200);
    }
    return r;
  };
  for (const address of ['127.0.0.2', '127.0.0.3']) {
    const r = await again(address, '/');
    check(`${address} loads the page once its flood has stopped`, r && r.status === 200, r ? `status ${r.status}` : 'no answer');
  }
  const released = await again('127.0.0.4', '/api/me', { Cookie: cookie });
  check('the SSE hog\'s live views are released when its streams close', released && released.status === 200 &&
    JSON.parse(released.body).live_views.yours === 0 && JSON.parse(released.body).live_views.all === 0,
    released ? released.body : 'no answer');

  const after = await request(http, { host: '127.0.0.1', port, path: '/' });
  check('the dashboard still serves and runs afterwards', after.status === 200 && running(dashboard), `status ${after.status}`);
  replay.kill('SIGTERM');
}

await run(main, { timeoutMs: 240000 });
