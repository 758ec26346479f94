// hotfire-dashboard in front of two hotfired (run by ctest as dashboard.multi_instance): what an
// operator sees behind a session-routing proxy, where each run lives on one of several
// instances. Real processes on loopback: two hotfired with the example tenants, the dashboard
// given both addresses, `hotfire replay` streaming the reference run into each. Through the
// dashboard's own HTTP API, as the page uses it, it checks that a viewer of tenant mascotte sees
// both of its runs, each attributed to the instance it lives on, and not the other tenant's run;
// then that when one instance dies the other's runs are still listed and the dead address is
// named as failing.
//
// Usage: node dashboard_multi.mjs <source dir> <hotfired> <hotfire> <hotfire-dashboard>
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';

import { exampleTokens, makeHarness, running, request as httpRequest } from './harness.mjs';

const [source, hotfiredBin, hotfireBin, dashboardBin] = process.argv.slice(2);
if (!dashboardBin) { console.error('usage: node dashboard_multi.mjs SOURCE HOTFIRED HOTFIRE DASHBOARD'); process.exit(2); }
const { tmp, check, start, waitForFile, run } = makeHarness('hotfire-dashboard-multi-');

const request = (options, body) => httpRequest(http, { host: '127.0.0.1', ...options }, body);

const tokens = exampleTokens(source);

function replay(port, runId, token) {
  execFileSync(hotfireBin, ['replay', '--speed', '0', '--progress', 'never', '--close=false', '--server', `127.0.0.1:${port}`,
    '--recording', path.join(source, 'tests/data/reference_run/recording.csv'),
    '--config', path.join(source, 'configs/reference_run.json'), '--run_id', runId, '--batch_samples', '1000',
    '--out_dir', path.join(tmp, runId)], { env: { ...process.env, HOTFIRE_TOKEN: token }, stdio: 'ignore' });
}

async function main() {
  const ports = [];
  const servers = [];
  for (const name of ['hotfired-a', 'hotfired-b']) {
    const child = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=', `--port_file=${tmp}/${name}.port`,
      `--tenants=${path.join(source, 'deploy/tenants.example.json')}`, '--drain_timeout_s=1'], name);
    servers.push(child);
    ports.push(await waitForFile(`${tmp}/${name}.port`, child, name));
  }
  const addresses = ports.map((p) => `127.0.0.1:${p}`);
  const dashboard = start(dashboardBin, ['--listen=127.0.0.1:0', `--port_file=${tmp}/dashboard.port`,
    `--hotfired=${addresses.join(',')}`], 'dashboard');
  const port = Number(await waitForFile(`${tmp}/dashboard.port`, dashboard, 'dashboard'));

  replay(ports[0], 'multi-run-a', tokens['mascotte/writer']);
  replay(ports[1], 'multi-run-b', tokens['mascotte/writer']);
  replay(ports[1], 'multi-run-demo', tokens['demo/writer']);

  const body = JSON.stringify({ token: tokens['mascotte/viewer'] });
  const login = await request({ port, path: '/api/login', method: 'POST',
    headers: { 'Content-Type': 'application/json', 'X-Hotfire-Dashboard': '1', 'Content-Length': Buffer.byteLength(body) } }, body);
  check('the viewer logs in', login.status === 200, `status ${login.status}: ${login.body}`);
  const cookie = String(login.headers['set-cookie'] || '').split(';')[0];

  const me = JSON.parse((await request({ port, path: '/api/me', headers: { Cookie: cookie } })).body);
  check('the dashboard names both instances', JSON.stringify(me.backends) === JSON.stringify(addresses), JSON.stringify(me));

  const list = async () => JSON.parse((await request({ port, path: '/api/sessions?closed=1', headers: { Cookie: cookie } })).body);
  const both = await list();
  const byRun = Object.fromEntries(both.sessions.map((s) => [s.run_id, s]));
  check('the run on the first instance is listed there', byRun['multi-run-a']?.backend === 0, JSON.stringify(both));
  check('the run on the second instance is listed there', byRun['multi-run-b']?.backend === 1, JSON.stringify(both));
  check("another tenant's run is not listed", !('multi-run-demo' in byRun));
  check('no instance is reported failing', both.errors.length === 0, JSON.stringify(both.errors));
  check('each run is listed once', both.sessions.length === 2, JSON.stringify(both.sessions.map((s) => s.run_id)));

  servers[1].kill('SIGKILL');
  await new Promise((r) => servers[1].once('exit', r));
  const one = await list();
  check('with the second instance dead, the first one\'s run is still listed',
    one.sessions.length === 1 && one.sessions[0].run_id === 'multi-run-a', JSON.stringify(one.sessions));
  check('the dead instance is named as failing', one.errors.length === 1 && one.errors[0].includes(addresses[1]),
    JSON.stringify(one.errors));
  check('the dashboard is still up', running(dashboard));
}

await run(main);
