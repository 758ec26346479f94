// HTTPS end-to-end test of hotfire-dashboard (run by ctest as dashboard.tls): real hotfired and
// the dashboard started with a certificate made here by openssl, a real TLS client (Node's
// https, trusting only that certificate). It checks that the page is served over HTTPS (Debian
// 12's civetweb crashed on the first HTTPS request before openssl3_compat/libssl.so), that a
// login over HTTPS reaches hotfired and sets a Secure cookie, that plain HTTP on the same port
// gets no page, and that the dashboard is still alive afterwards.
//
// Usage: node dashboard_tls.mjs <source dir> <hotfired> <hotfire-dashboard>
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import https from 'node:https';
import path from 'node:path';

import { makeHarness, request as httpRequest, running } from './harness.mjs';

const [source, hotfiredBin, dashboardBin] = process.argv.slice(2);
if (!dashboardBin) { console.error('usage: node dashboard_tls.mjs SOURCE HOTFIRED DASHBOARD'); process.exit(2); }
const { tmp, check, start, waitForFile, run } = makeHarness('hotfire-dashboard-tls-');

const request = (mod, options, body) => httpRequest(mod, { timeout: 10000, ...options }, body);

async function main() {
  const cert = path.join(tmp, 'cert.pem'), key = path.join(tmp, 'key.pem');
  execFileSync('openssl', ['req', '-x509', '-newkey', 'rsa:2048', '-nodes', '-days', '2', '-subj', '/CN=localhost',
    '-addext', 'subjectAltName=IP:127.0.0.1,DNS:localhost', '-keyout', key, '-out', cert], { stdio: 'ignore' });
  const hotfired = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=', `--port_file=${tmp}/hotfired.port`,
    `--tenants=${path.join(source, 'deploy/tenants.example.json')}`], 'hotfired');
  const hotfiredPort = await waitForFile(`${tmp}/hotfired.port`, hotfired, 'hotfired');
  const dashboard = start(dashboardBin, ['--listen=127.0.0.1:0', `--port_file=${tmp}/dashboard.port`,
    `--hotfired=127.0.0.1:${hotfiredPort}`, `--tls_cert=${cert}`, `--tls_key=${key}`], 'dashboard');
  const port = Number(await waitForFile(`${tmp}/dashboard.port`, dashboard, 'dashboard'));
  const ca = fs.readFileSync(cert);

  const page = await request(https, { host: '127.0.0.1', port, path: '/', ca });
  check('the page is served over HTTPS', page.status === 200 && page.body.includes('<html'), `status ${page.status}`);

  const token = fs.readFileSync(path.join(source, 'deploy/tenants.example.tokens.txt'), 'utf8').split('\n')
    .map((l) => l.split(/\s+/)).find((f) => f[0] === 'mascotte' && f[1] === 'viewer')[2];
  const body = JSON.stringify({ token });
  const login = await request(https, { host: '127.0.0.1', port, path: '/api/login', method: 'POST', ca,
    headers: { 'Content-Type': 'application/json', 'X-Hotfire-Dashboard': '1', 'Content-Length': Buffer.byteLength(body) } }, body);
  const cookie = String(login.headers['set-cookie'] || '');
  check('a login over HTTPS reaches hotfired', login.status === 200, `status ${login.status}: ${login.body}`);
  check('the login cookie is Secure, HttpOnly and SameSite=Strict',
    /;\s*Secure/i.test(cookie) && /HttpOnly/i.test(cookie) && /SameSite=Strict/i.test(cookie), cookie);
  check('the token is not the cookie', !cookie.includes(token));

  let plain = null;
  try {
    plain = await request(http, { host: '127.0.0.1', port, path: '/' });
  } catch (e) {
    plain = { status: 0, body: String(e) };
  }
  check('plain HTTP on the HTTPS port gets no page', !(plain.status === 200 && plain.body.includes('<html')), `status ${plain.status}`);

  const again = await request(https, { host: '127.0.0.1', port, path: '/', ca });
  check('the dashboard still serves after those requests', again.status === 200 && running(dashboard));
}

await run(main);
