// Browser end-to-end test of hotfire-dashboard (run by ctest as dashboard.browser_e2e).
//
// Starts real hotfired (the example tenants) and hotfire-dashboard on loopback ports, replays
// tests/data/reference_run through `hotfire replay`, and drives Debian's chromium with
// playwright-core: log in as the viewer, see the run appear and follow it live, check that the
// flag lane is on during the labelled leak and that the alarm list holds exactly the episodes
// `hotfire detect` finds offline, see an acknowledgement refused for the viewer, then log in as
// the operator, acknowledge, and find the acknowledgement in hotfired's export of the run.
// Saves screenshots under the build directory (argv[2]).
//
// Usage: node dashboard_e2e.mjs <source dir> <artifact dir> <hotfired> <hotfire> <hotfire-dashboard>
import { execFileSync, spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';

import { makeHarness } from './harness.mjs';

const [source, artifacts, hotfiredBin, hotfireBin, dashboardBin] = process.argv.slice(2);
if (!dashboardBin) { console.error('usage: node dashboard_e2e.mjs SOURCE ARTIFACTS HOTFIRED HOTFIRE DASHBOARD'); process.exit(2); }
const { tmp, check, start, waitForFile, run } = makeHarness('hotfire-dashboard-e2e-');
fs.mkdirSync(artifacts, { recursive: true });

const tokens = Object.fromEntries(fs.readFileSync(path.join(source, 'deploy/tenants.example.tokens.txt'), 'utf8')
  .trim().split('\n').map((l) => l.split(/\s+/)).filter((f) => f[0] === 'mascotte').map((f) => [f[1], f[2]]));

// The offline truth: `hotfire detect` on the same recording and configuration.
function offlineEpisodes() {
  const out = path.join(tmp, 'offline');
  execFileSync(hotfireBin, ['detect', '--quiet', '--config', path.join(source, 'configs/reference_run.json'),
    '--recording', path.join(source, 'tests/data/reference_run/recording.csv'), '--out_dir', out]);
  const [head, ...rows] = fs.readFileSync(path.join(out, 'episodes.csv'), 'utf8').trim().split('\n');
  const cols = head.split(',');
  return rows.map((r) => Object.fromEntries(r.split(',').map((v, i) => [cols[i], v])));
}

function labelledFault() {
  const [, ...rows] = fs.readFileSync(path.join(source, 'tests/data/reference_run/labels.csv'), 'utf8').trim().split('\n');
  const fault = rows.map((r) => r.split(',')).find((f) => f[2] === 'fault');
  return { start: Number(fault[0]) / 1e9, end: Number(fault[1]) / 1e9, name: fault[3] };
}

async function login(page, token) {
  await page.fill('#token', token);
  await page.click('#login-form button[type=submit]');
  await page.waitForSelector('#app:not([hidden])');
}

// An alarm of an event several detectors raised is a row inside its group's: expanded first.
// The alarm list is rebuilt as the run's history arrives (and emptied when the page follows the
// run anew), so the row is looked up when it is there, not at one instant that may fall between.
async function showEpisode(page, id) {
  const row = `#alarms tr[data-episode="${id}"]`;
  const found = await page.waitForFunction((selector) => {
    const tr = document.querySelector(selector);
    if (!tr) return null;
    return tr.hidden ? { group: tr.dataset.memberOf } : { group: null };
  }, row, { timeout: 30000 });
  const { group } = await found.jsonValue();
  if (group) await page.click(`button[data-expand="${group}"]`);
  await page.waitForSelector(`${row} button[data-ack]`, { state: 'visible', timeout: 30000 });
}

async function main() {
  const hotfiredPort = path.join(tmp, 'hotfired.port');
  const hotfired = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=127.0.0.1:0', `--port_file=${hotfiredPort}`,
    `--tenants=${path.join(source, 'deploy/tenants.example.json')}`, '--replay_buffer_samples=100000',
    '--drain_timeout_s=1'], 'hotfired');
  const grpcPort = await waitForFile(hotfiredPort, hotfired, 'hotfired');
  const dashPort = path.join(tmp, 'dashboard.port');
  const dashboard = start(dashboardBin, ['--listen=127.0.0.1:0', `--port_file=${dashPort}`,
    `--hotfired=127.0.0.1:${grpcPort}`], 'dashboard');
  const url = `http://127.0.0.1:${await waitForFile(dashPort, dashboard, 'dashboard')}/`;

  const episodes = offlineEpisodes();
  const fault = labelledFault();
  console.log(`# offline: ${episodes.length} episodes; labelled ${fault.name} ${fault.start}..${fault.end} s`);

  const context = await chromium.launchPersistentContext(path.join(tmp, 'chromium-profile'), {
    executablePath: '/usr/bin/chromium', headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1680, height: 1050 },
  });
  const page = context.pages()[0] || await context.newPage();
  page.on('pageerror', (e) => check('no script error on the page', false, String(e)));

  await page.goto(url);
  await page.waitForSelector('#login:not([hidden])');
  await page.fill('#token', 'not-a-token');
  await page.click('#login-form button[type=submit]');
  await page.waitForFunction(() => document.querySelector('#login-error').textContent.length > 0);
  check('a wrong token is refused with hotfired\'s reason',
    /refused/.test(await page.textContent('#login-error')), await page.textContent('#login-error'));
  await login(page, tokens.viewer);
  check('the header names the tenant and role', /mascotte.*viewer/.test(await page.textContent('#who')));
  const cookies = await context.cookies();
  const cookie = cookies.find((c) => c.name === 'hfd_session');
  check('the login cookie is HttpOnly and SameSite=Strict, and is not the token',
    cookie && cookie.httpOnly && cookie.sameSite === 'Strict' && cookie.value !== tokens.viewer && /^[0-9a-f]{32}$/.test(cookie.value));

  // The bench replays the reference run (60 s) at 10x while the page follows the newest live run.
  const runId = `e2e-${Date.now()}`;
  const replay = spawn(hotfireBin, ['replay', '--server', `127.0.0.1:${grpcPort}`, '--token', tokens.writer,
    '--recording', path.join(source, 'tests/data/reference_run/recording.csv'),
    '--config', path.join(source, 'configs/reference_run.json'), '--run_id', runId, '--speed', '10',
    '--progress', 'never', '--close=false', '--bench', 'mascotte', '--operator_name', 'e2e test', '--out_dir', path.join(tmp, 'live')],
  { stdio: ['ignore', 'pipe', 'pipe'] });
  let replayOut = '';
  replay.stdout.on('data', (d) => { replayOut += d; });
  replay.stderr.on('data', (d) => { replayOut += d; });
  const replayDone = new Promise((r) => replay.on('exit', r));

  await page.waitForSelector(`#session-list li .rid:text("${runId}")`, { timeout: 30000 });
  check('the run appears in the session list', true);
  await page.waitForFunction((id) => document.querySelector('#run-id').textContent === id, runId, { timeout: 30000 });
  check('the page follows the newest live run', true);
  await page.waitForFunction(() => document.querySelector('#run-state').textContent === 'live', null, { timeout: 30000 });
  // Mid-run, during the leak: the flag lane is on.
  await page.waitForFunction((f) => {
    const run = window.hotfireDashboard.run();
    return run && run.lastT > f.start + 6;
  }, fault, { timeout: 60000 });
  await page.waitForTimeout(400);  // one redraw
  await page.screenshot({ path: path.join(artifacts, 'dashboard-live.png') });

  const code = await replayDone;
  check('the replay finished', code === 0, replayOut);
  // The bench stopped streaming but did not close the run: the lanes must say so.
  await page.waitForFunction(() => [...document.querySelectorAll('#status tr')].every((tr) => tr.dataset.status === 'stalled'),
    null, { timeout: 30000 });
  check('a run whose bench stopped streaming reads as stalled, not as all clear', true);

  const pageEpisodes = await page.evaluate(() => [...window.hotfireDashboard.run().episodes.values()]);
  check('the alarm list holds as many episodes as hotfire detect finds offline', pageEpisodes.length === episodes.length,
    `page ${pageEpisodes.length}, offline ${episodes.length}`);
  const startKey = Object.keys(episodes[0] || {}).find((k) => /start/.test(k));
  for (const e of episodes) {
    const start = Number(e[startKey]) / (startKey.endsWith('_ns') ? 1e9 : 1);
    const match = pageEpisodes.find((p) => p.detector_name === e.detector && Math.abs(p.start - start) < 1e-6);
    check(`episode of ${e.detector} at ${start.toFixed(3)} s is listed`, !!match, JSON.stringify(e));
  }
  const inFault = episodes.filter((e) => {
    const s = Number(e[startKey]) / (startKey.endsWith('_ns') ? 1e9 : 1);
    return s >= fault.start && s <= fault.end;
  });
  check('hotfire detect raises at least one alarm during the labelled leak', inFault.length > 0);
  for (const det of [...new Set(inFault.map((e) => e.detector))]) {
    const iv = await page.evaluate((n) => window.hotfireDashboard.flagIntervals(n), det);
    check(`the flag lane of ${det} is on during the labelled leak`,
      iv.some((v) => v.end > fault.start && v.start < fault.end), JSON.stringify(iv));
    const rows = await page.$$eval('#alarms tr[data-episode]', (trs, n) => trs.filter((tr) => tr.querySelector('.det').textContent === n)
      .map((tr) => Number(tr.querySelector('td.time .start').textContent.replace(' s', ''))), det);
    check(`the alarm list shows ${det}'s leak alarm with its start time`,
      rows.some((t) => t >= fault.start - 0.01 && t <= fault.end), JSON.stringify(rows));
  }
  const disarmedBefore = await page.evaluate(() => {
    const run = window.hotfireDashboard.run();
    return run.changes[0].filter((c) => c.t < 5).map((c) => c.state);
  });
  check('the disarmed start-up shows as not monitoring', disarmedBefore.includes('disarmed'), JSON.stringify(disarmedBefore));

  // A viewer may not acknowledge: hotfired refuses, the page says why.
  const first = pageEpisodes.sort((a, b) => a.id - b.id)[0];
  await showEpisode(page, first.id);
  await page.click(`button[data-ack="${first.id}"]`);
  await page.fill('#ack-by', 'Viewer Person');
  await page.click('#ack-submit');
  await page.waitForFunction(() => document.querySelector('#ack-error').textContent.length > 0);
  const refusal = await page.textContent('#ack-error');
  check('a viewer\'s acknowledgement is refused, naming the operator role', /operator/.test(refusal) && /viewer/.test(refusal), refusal);
  await page.click('#ack-cancel');

  // The operator acknowledges; it shows on the page and is in the run's record.
  await page.click('#logout');
  await page.waitForSelector('#login:not([hidden])');
  await login(page, tokens.operator);
  await page.click(`#session-list li[data-session] .rid:text("${runId}")`);
  await page.waitForSelector(`#alarms tr[data-episode="${first.id}"] button[data-ack]`, { state: 'attached', timeout: 30000 });
  await showEpisode(page, first.id);
  await page.click(`button[data-ack="${first.id}"]`);
  await page.fill('#ack-by', 'T. Director');
  await page.fill('#ack-note', 'seen on the dashboard');
  await page.click('#ack-submit');
  await page.waitForFunction((id) => {
    const tr = document.querySelector(`#alarms tr[data-episode="${id}"]`);
    return tr && /T\. Director/.test(tr.textContent);
  }, first.id, { timeout: 30000 });
  check('the operator\'s acknowledgement shows in the alarm list', true);
  const sessionId = await page.evaluate(() => window.hotfireDashboard.run().session.session_id);
  execFileSync(hotfireBin, ['sessions', 'close', '--server', `127.0.0.1:${grpcPort}`, '--token', tokens.writer,
    '--session', sessionId]);
  await page.waitForFunction(() => document.querySelector('#run-state').textContent === 'closed', null, { timeout: 30000 });
  const statusAfter = await page.$$eval('#status tr', (trs) => trs.map((tr) => tr.dataset.status));
  check('after the run is closed, every lane reads as ended', statusAfter.every((s) => s === 'ended'), statusAfter);
  const verdictAfter = await page.$eval('#verdict', (v) => ({ kind: v.dataset.verdict, text: v.textContent }));
  check('the verdict says the run is closed and how many alarms its record holds', verdictAfter.kind === 'ended' &&
    verdictAfter.text.startsWith('RUN CLOSED') && verdictAfter.text.includes(`${episodes.length} alarms in its record`), JSON.stringify(verdictAfter));
  check('the header counts the alarms still unacknowledged', await page.$eval('#count-unacked', (c) => c.dataset.count) === String(episodes.length - 1));
  execFileSync(hotfireBin, ['sessions', 'export', '--server', `127.0.0.1:${grpcPort}`, '--token', tokens.viewer,
    '--session', sessionId, '--out_dir', path.join(tmp, 'export')]);
  const exported = fs.readFileSync(path.join(tmp, 'export/export.json'), 'utf8');
  check('the acknowledgement and who made it are in hotfired\'s record of the run',
    /T\. Director/.test(exported) && /seen on the dashboard/.test(exported));

  // Zoom on the leak, for the screenshot a test director sees.
  await page.evaluate((f) => { document.querySelector('#follow').click(); }, fault);
  await page.waitForTimeout(500);
  await page.screenshot({ path: path.join(artifacts, 'dashboard.png'), fullPage: true });
  console.log(`# screenshots: ${path.join(artifacts, 'dashboard.png')}, dashboard-live.png`);
  await context.close();
}

await run(main, { timeoutMs: 300000 });
