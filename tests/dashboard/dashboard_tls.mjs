// HTTPS for hotfire-dashboard as it is deployed (run by ctest as dashboard.tls): TLS terminated
// by Debian's nginx with the shipped deploy/nginx/dashboard.conf and hotfire-dashboard-proxy.conf
// (only the port, the folders and the upstream's address rewritten), in front of a real
// hotfired and the dashboard on plain HTTP with --trusted_proxies=127.0.0.1. A real TLS client
// (Node's https, trusting only the certificate made here by openssl) checks: the page over
// HTTPS; a login through to hotfired whose cookie is Secure, HttpOnly and SameSite=Strict and
// not the token; a live view whose first event arrives through nginx while the stream stays
// open (nginx does not buffer it); live views counted under the browser's address that nginx
// passes on (X-Real-IP), not nginx's; plain HTTP on the TLS port gets no page; and the
// dashboard's own --tls_cert refused with exit 2, naming nginx.
//
// Usage: node dashboard_tls.mjs <source dir> <hotfired> <hotfire> <hotfire-dashboard>
import { execFileSync, spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import https from 'node:https';
import path from 'node:path';

import { exampleTokens, makeHarness, request as httpRequest, running } from './harness.mjs';

const [source, hotfiredBin, hotfireBin, dashboardBin] = process.argv.slice(2);
if (!dashboardBin) { console.error('usage: node dashboard_tls.mjs SOURCE HOTFIRED HOTFIRE DASHBOARD'); process.exit(2); }
const { tmp, check, start, waitForFile, run } = makeHarness('hotfire-dashboard-tls-');
const tokens = exampleTokens(source);
const NGINX = '/usr/sbin/nginx';

const request = (mod, options, body) => httpRequest(mod, { timeout: 10000, ...options }, body);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// deploy/nginx's dashboard configuration with what this machine needs rewritten.
function nginxConf(port, dashboardPort, tls) {
  const dir = path.join(tmp, 'nginx');
  fs.mkdirSync(dir);
  fs.copyFileSync(path.join(source, 'deploy/nginx/hotfire-dashboard-proxy.conf'), path.join(dir, 'hotfire-dashboard-proxy.conf'));
  let conf = fs.readFileSync(path.join(source, 'deploy/nginx/dashboard.conf'), 'utf8');
  const edits = [
    ['listen 8443 ssl;', `listen 127.0.0.1:${port} ssl;`],
    ['server 127.0.0.1:8080;', `server 127.0.0.1:${dashboardPort};`],
    ['/etc/nginx/hotfire-tls/', `${tls}/`],
    ['error_log stderr warn;', `error_log ${dir}/error.log info;`],
  ];
  for (const [from, to] of edits) {
    if (!conf.includes(from)) throw new Error(`deploy/nginx/dashboard.conf no longer has '${from}'`);
    conf = conf.split(from).join(to);
  }
  conf = conf.replace(/(pid|_temp_path) \/tmp\//g, `$1 ${dir}/`);
  fs.writeFileSync(path.join(dir, 'dashboard.conf'), conf);
  return { dir, conf: path.join(dir, 'dashboard.conf') };
}

function freePort() {
  return new Promise((resolve) => {
    const s = http.createServer().listen(0, '127.0.0.1', () => { const { port } = s.address(); s.close(() => resolve(port)); });
  });
}

async function main() {
  const tls = path.join(tmp, 'tls');
  fs.mkdirSync(tls);
  execFileSync('openssl', ['req', '-x509', '-newkey', 'rsa:2048', '-nodes', '-days', '2', '-subj', '/CN=localhost',
    '-addext', 'subjectAltName=IP:127.0.0.1,DNS:localhost', '-keyout', path.join(tls, 'tls.key'),
    '-out', path.join(tls, 'tls.crt')], { stdio: 'ignore' });
  const ca = fs.readFileSync(path.join(tls, 'tls.crt'));

  const old = spawnSync(dashboardBin, ['--listen=127.0.0.1:0', '--hotfired=127.0.0.1:1',
    `--tls_cert=${path.join(tls, 'tls.crt')}`, `--tls_key=${path.join(tls, 'tls.key')}`], { encoding: 'utf8' });
  check('the dashboard refuses --tls_cert with exit 2, naming nginx and its configuration',
    old.status === 2 && /nginx/.test(old.stderr) && old.stderr.includes('deploy/nginx/dashboard.conf'), `${old.status}: ${old.stderr}`);

  const hotfired = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=', `--port_file=${tmp}/hotfired.port`,
    `--tenants=${path.join(source, 'deploy/tenants.example.json')}`, '--drain_timeout_s=1'], 'hotfired');
  const hotfiredPort = await waitForFile(`${tmp}/hotfired.port`, hotfired, 'hotfired');
  const dashboard = start(dashboardBin, ['--listen=127.0.0.1:0', `--port_file=${tmp}/dashboard.port`,
    `--hotfired=127.0.0.1:${hotfiredPort}`, '--trusted_proxies=127.0.0.1'], 'dashboard');
  const dashboardPort = Number(await waitForFile(`${tmp}/dashboard.port`, dashboard, 'dashboard'));

  const port = await freePort();
  const nginx = nginxConf(port, dashboardPort, tls);
  const test = spawnSync(NGINX, ['-t', '-p', nginx.dir, '-c', nginx.conf], { encoding: 'utf8' });
  check('nginx accepts the shipped configuration', test.status === 0, test.stderr);
  const proxy = start(NGINX, ['-p', nginx.dir, '-c', nginx.conf, '-g', 'daemon off;'], 'nginx');
  const via = (localAddress) => ({ host: '127.0.0.1', port, ca, localAddress });
  let page = null;
  for (let i = 0; i < 100 && running(proxy); i++) {
    page = await request(https, { ...via('127.0.0.1'), path: '/' }).catch(() => null);
    if (page) break;
    await sleep(100);
  }
  check('the page is served over HTTPS through nginx', page && page.status === 200 && page.body.includes('<html'),
    page ? `status ${page.status}` : 'no answer');

  const body = JSON.stringify({ token: tokens['mascotte/viewer'] });
  const login = await request(https, { ...via('127.0.0.5'), path: '/api/login', method: 'POST',
    headers: { 'Content-Type': 'application/json', 'X-Hotfire-Dashboard': '1', 'Content-Length': Buffer.byteLength(body) } }, body);
  const setCookie = String(login.headers['set-cookie'] || '');
  check('a login over HTTPS reaches hotfired', login.status === 200, `status ${login.status}: ${login.body}`);
  check('the login cookie is Secure, HttpOnly and SameSite=Strict',
    /;\s*Secure/i.test(setCookie) && /HttpOnly/i.test(setCookie) && /SameSite=Strict/i.test(setCookie), setCookie);
  check('the token is not the cookie', !setCookie.includes(tokens['mascotte/viewer']));
  const cookie = setCookie.split(';')[0];

  // An open run to watch: created by a replay of no samples' worth of time, left open.
  const runId = `tls-${Date.now()}`;
  const replay = spawnSync(hotfireBin, ['replay', '--server', `127.0.0.1:${hotfiredPort}`, '--token', tokens['mascotte/writer'],
    '--recording', path.join(source, 'tests/data/reference_run/recording.csv'),
    '--config', path.join(source, 'configs/reference_run.json'), '--run_id', runId, '--speed', '0',
    '--progress', 'never', '--close=false', '--bench', 'mascotte'], { encoding: 'utf8' });
  check('a run is replayed and left open', replay.status === 0, replay.stderr);
  const list = await request(https, { ...via('127.0.0.5'), path: '/api/sessions?closed=0', headers: { Cookie: cookie } });
  const session = list.status === 200 && JSON.parse(list.body).sessions.find((s) => s.run_id === runId);
  check('the run is listed through nginx', Boolean(session), list.body);

  // A live view through nginx: its first event arrives while the stream is still open.
  const stream = await new Promise((resolve) => {
    const req = https.get({ ...via('127.0.0.5'), path: `/api/watch?backend=0&session=${encodeURIComponent(session.session_id)}`,
      headers: { Cookie: cookie } }, (res) => {
      let text = '';
      res.on('data', (d) => { text += d; if (text.includes('event: session')) resolve({ status: res.statusCode, text, req, open: !res.complete }); });
      res.on('end', () => resolve({ status: res.statusCode, text, req, open: false }));
    });
    req.on('error', (e) => resolve({ status: 0, text: String(e), req, open: false }));
    setTimeout(() => resolve({ status: -1, text: 'no event within 20 s', req, open: false }), 20000);
  });
  check('a live view\'s first event arrives through nginx while the stream stays open',
    stream.status === 200 && stream.text.includes('event: session') && stream.open, `${stream.status}: ${stream.text.slice(0, 200)}`);
  const mine = await request(https, { ...via('127.0.0.5'), path: '/api/me', headers: { Cookie: cookie } });
  const other = await request(https, { ...via('127.0.0.6'), path: '/api/me', headers: { Cookie: cookie } });
  const yours = (r) => (r.status === 200 ? JSON.parse(r.body).live_views.yours : null);
  check('the live view counts under the browser\'s address (X-Real-IP), not nginx\'s',
    yours(mine) === 1 && yours(other) === 0, `${mine.body} / ${other.body}`);
  stream.req.destroy();

  let plain = null;
  try {
    plain = await request(http, { host: '127.0.0.1', port, path: '/' });
  } catch (e) {
    plain = { status: 0, body: String(e) };
  }
  check('plain HTTP on the TLS port gets no page', !(plain.status === 200 && plain.body.includes('<html')), `status ${plain.status}`);

  const again = await request(https, { ...via('127.0.0.1'), path: '/' });
  check('the dashboard and nginx still serve afterwards', again.status === 200 && running(dashboard) && running(proxy));
}

await run(main, { timeoutMs: 120000 });
