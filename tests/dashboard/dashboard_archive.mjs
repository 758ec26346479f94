// The dashboard's view of the run archive (run by ctest as dashboard.archive): a run closed long
// enough ago that hotfired's live registry has forgotten it, listed and read from
// DIR/archive.sqlite3 in a real browser. Real processes on loopback: hotfired A with
// `--data_dir --closed_retention_s=1`, hotfired B without a data directory (no archive), the
// dashboard in front of both, `hotfire replay` streaming the reference run into A and closing it.
// Once A has archived the run and forgotten it (gone from the live list), it checks through the
// HTTP API that the archive list has it (archived, on A), that B is reported as having no archive
// rather than as unreachable, that the run's record holds one RAISED alarm per line of the
// replay's episodes.csv, and that another tenant's login sees neither the run nor is shown as
// the mascotte run's owner; then, in Debian's chromium through playwright-core, that ticking
// "archive" lists it with an "archived" badge, that clicking it shows those alarms without
// opening a watch, that the facts say it comes from the run archive, and that the page is not
// clipped at 1366 and 1920 px wide. Screenshots go to the artifact folder (argv[2]).
//
// Usage: node dashboard_archive.mjs <source dir> <artifact dir> <hotfired> <hotfire> <hotfire-dashboard>
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { chromium } from 'playwright-core';

import { exampleTokens, makeHarness, request as httpRequest } from './harness.mjs';

const [source, artifacts, hotfiredBin, hotfireBin, dashboardBin] = process.argv.slice(2);
if (!dashboardBin) { console.error('usage: node dashboard_archive.mjs SOURCE ARTIFACTS HOTFIRED HOTFIRE DASHBOARD'); process.exit(2); }
const { tmp, check, start, waitForFile, run } = makeHarness('hotfire-dashboard-archive-');
fs.mkdirSync(artifacts, { recursive: true });

const tokens = exampleTokens(source);

const request = (options, body) => httpRequest(http, { host: '127.0.0.1', ...options }, body);

// The replay closes the run at its end (--close's default), so that hotfired archives it.
function replay(port, runId, token) {
  return execFileSync(hotfireBin, ['replay', '--speed', '0', '--progress', 'never', '--server', `127.0.0.1:${port}`,
    '--recording', path.join(source, 'tests/data/reference_run/recording.csv'),
    '--config', path.join(source, 'configs/reference_run.json'), '--run_id', runId, '--batch_samples', '1000',
    '--bench', 'mascotte', '--out_dir', path.join(tmp, runId)], { env: { ...process.env, HOTFIRE_TOKEN: token }, encoding: 'utf8' });
}

// Episodes the replay saw, from its own episodes.csv (a header, then one line per episode).
function episodeLines(runId) {
  const lines = fs.readFileSync(path.join(tmp, runId, 'episodes.csv'), 'utf8').trim().split('\n');
  return lines.length - 1;
}

// run id -> session id of the runs hotfired logged as archived ({"event":"run_archived", ...}).
function archivedInLog(name) {
  const ids = new Map();
  for (const line of fs.readFileSync(path.join(tmp, `${name}.log`), 'utf8').split('\n')) {
    if (!line.startsWith('{')) continue;
    try {
      const e = JSON.parse(line);
      if (e.event === 'run_archived') ids.set(e.run_id, e.session);
    } catch (err) { /* not a log record */ }
  }
  return ids;
}

async function until(what, probe, timeoutMs = 30000) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const value = await probe();
    if (value) return value;
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs / 1000} s waiting until ${what}`);
    await new Promise((r) => setTimeout(r, 200));
  }
}

async function loginCookie(port, token) {
  const body = JSON.stringify({ token });
  const r = await request({ port, path: '/api/login', method: 'POST',
    headers: { 'Content-Type': 'application/json', 'X-Hotfire-Dashboard': '1', 'Content-Length': Buffer.byteLength(body) } }, body);
  if (r.status !== 200) throw new Error(`login: status ${r.status}: ${r.body}`);
  return String(r.headers['set-cookie'] || '').split(';')[0];
}

async function getJson(port, cookie, p) {
  const r = await request({ port, path: p, headers: { Cookie: cookie } });
  if (r.status !== 200) throw new Error(`GET ${p}: status ${r.status}: ${r.body}`);
  return JSON.parse(r.body);
}

// Whether every element the runs list and the run's header show lies inside the window and
// inside its own panel: nothing cut off or pushed out at this width.
async function layoutProblems(page) {
  return page.evaluate(() => {
    const problems = [];
    const doc = document.documentElement;
    if (doc.scrollWidth > window.innerWidth) problems.push(`page ${doc.scrollWidth} px wide in a ${window.innerWidth} px window`);
    const aside = document.querySelector('aside.sessions').getBoundingClientRect();
    for (const e of document.querySelectorAll('.sessions-head > *, #session-list li, #session-list .badge')) {
      const r = e.getBoundingClientRect();
      if (r.left < aside.left - 0.5 || r.right > aside.right + 0.5) problems.push(`"${e.textContent.trim()}" spans ${r.left}..${r.right}, the list ${aside.left}..${aside.right}`);
    }
    const view = document.querySelector('section.view').getBoundingClientRect();
    // Content wider than its box either spills over its neighbour or hides behind a scroll bar.
    for (const e of document.querySelectorAll('.run-title, #run-facts, .lanes-card, .alarms-card, .alarms-scroll')) {
      const r = e.getBoundingClientRect();
      if (r.right > view.right + 0.5) problems.push(`${e.id || e.className} ends at ${r.right}, the view at ${view.right}`);
      if (e.scrollWidth > e.clientWidth + 1) problems.push(`${e.id || e.className}: ${e.scrollWidth} px of content in ${e.clientWidth} px`);
    }
    return problems;
  });
}

async function main() {
  fs.mkdirSync(path.join(tmp, 'data'));  // hotfired writes into a data directory, it does not make one
  const withArchive = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=', `--port_file=${tmp}/hotfired-a.port`,
    `--tenants=${path.join(source, 'deploy/tenants.example.json')}`, '--drain_timeout_s=1',
    `--data_dir=${tmp}/data`, '--closed_retention_s=1'], 'hotfired-a');
  const portA = await waitForFile(`${tmp}/hotfired-a.port`, withArchive, 'hotfired-a');
  const noArchive = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=', `--port_file=${tmp}/hotfired-b.port`,
    `--tenants=${path.join(source, 'deploy/tenants.example.json')}`, '--drain_timeout_s=1'], 'hotfired-b');
  const portB = await waitForFile(`${tmp}/hotfired-b.port`, noArchive, 'hotfired-b');
  const addresses = [`127.0.0.1:${portA}`, `127.0.0.1:${portB}`];
  const dashboard = start(dashboardBin, ['--listen=127.0.0.1:0', `--port_file=${tmp}/dashboard.port`,
    `--hotfired=${addresses.join(',')}`], 'dashboard');
  const port = Number(await waitForFile(`${tmp}/dashboard.port`, dashboard, 'dashboard'));

  const runId = `archive-run-${Date.now()}`;
  const demoRunId = `${runId}-demo`;
  replay(portA, runId, tokens['mascotte/writer']);
  replay(portA, demoRunId, tokens['demo/writer']);
  const episodes = episodeLines(runId);
  console.log(`# replay: ${episodes} episodes in ${runId}/episodes.csv`);
  check('the reference run raises alarms (else the record below would prove little)', episodes > 0);

  const viewer = await loginCookie(port, tokens['mascotte/viewer']);
  // Archived once closed, then forgotten by the live registry about a second later
  // (--closed_retention_s=1): only then does the page depend on the archive to show it.
  const sessionId = await until('hotfired logs the run as archived', () => archivedInLog('hotfired-a').get(runId));
  check('hotfired logs run_archived for the run', true);
  await until('the live registry forgets the run', async () =>
    !(await getJson(port, viewer, '/api/sessions?closed=1')).sessions.some((s) => s.run_id === runId));
  check('the live registry has forgotten the run', true);

  const archive = await getJson(port, viewer, '/api/sessions?archived=1');
  const listed = archive.sessions.filter((s) => s.run_id === runId);
  check('the archive list has the run once', listed.length === 1, JSON.stringify(archive.sessions));
  const entry = listed[0] || {};
  check('it is marked archived, closed, on the instance with the archive', entry.archived === true && entry.state === 'closed' &&
    entry.backend === 0 && entry.session_id === sessionId, JSON.stringify(entry));
  check('its alarm count is the replay\'s', entry.alarms_raised === episodes, `listed ${entry.alarms_raised}, episodes.csv ${episodes}`);
  check("another tenant's archived run is not in the viewer's archive list",
    !archive.sessions.some((s) => s.run_id === demoRunId), JSON.stringify(archive.sessions.map((s) => s.run_id)));
  check('the instance without an archive is reported as having none, not as unreachable',
    archive.errors.length === 1 && archive.errors[0].startsWith(`${addresses[1]}: keeps no run archive`) &&
    !/unreachable/.test(archive.errors[0]), JSON.stringify(archive.errors));
  const liveList = await getJson(port, viewer, '/api/sessions?closed=1');
  check('the live list reports no error and marks nothing archived',
    liveList.errors.length === 0 && liveList.sessions.every((s) => s.archived === false), JSON.stringify(liveList));

  const record = await getJson(port, viewer, `/api/alarms?backend=0&session=${encodeURIComponent(sessionId)}`);
  const raised = record.alarms.filter((a) => a.kind === 'raised');
  check('the archived record holds one RAISED alarm per episode of the replay', raised.length === episodes,
    `record ${raised.length}, episodes.csv ${episodes}`);

  // Tenant demo (its only example token is a writer's, which may view) sees its own archived
  // run and not mascotte's.
  const demo = await loginCookie(port, tokens['demo/writer']);
  const demoArchive = await getJson(port, demo, '/api/sessions?archived=1');
  check("tenant demo's archive list has its own run and not mascotte's",
    demoArchive.sessions.some((s) => s.run_id === demoRunId) && !demoArchive.sessions.some((s) => s.run_id === runId),
    JSON.stringify(demoArchive.sessions.map((s) => s.run_id)));
  const foreign = await request({ port, path: `/api/alarms?backend=0&session=${encodeURIComponent(sessionId)}`, headers: { Cookie: demo } });
  check("tenant demo cannot read mascotte's archived record", foreign.status === 404, `status ${foreign.status}: ${foreign.body}`);

  // The page, as the mascotte viewer.
  const context = await chromium.launchPersistentContext(path.join(tmp, 'chromium-profile'), {
    executablePath: '/usr/bin/chromium', headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1366, height: 768 },
  });
  const page = context.pages()[0] || await context.newPage();
  page.on('pageerror', (e) => check('no script error on the page', false, String(e)));
  const watches = [];
  page.on('request', (r) => { if (new URL(r.url()).pathname === '/api/watch') watches.push(r.url()); });

  await page.goto(`http://127.0.0.1:${port}/`);
  await page.fill('#token', tokens['mascotte/viewer']);
  await page.click('#login-form button[type=submit]');
  await page.waitForSelector('#app:not([hidden])');
  check('the run is not in the page\'s recent list any more',
    !(await page.$$eval('#session-list li[data-session]', (lis) => lis.map((li) => li.dataset.session))).includes(sessionId));

  await page.check('#show-archived');
  const item = `#session-list li[data-session="${sessionId}"]`;
  await page.waitForSelector(item, { timeout: 30000 });
  check('with "archive" ticked, the run is listed', true);
  check('it carries the "archived" badge',
    (await page.$$eval(`${item} .badge`, (bs) => bs.map((b) => b.textContent))).includes('archived'));
  check('"recent" and "follow newest live" are greyed out in archive mode',
    await page.isDisabled('#show-closed') && await page.isDisabled('#follow-newest'));
  check('the instance without an archive is named under the list',
    (await page.textContent('#sessions-error')).includes(`${addresses[1]}: keeps no run archive`), await page.textContent('#sessions-error'));

  await page.click(item);
  // One row per episode (those of one event also under their group's row, docs/dashboard.md).
  await page.waitForFunction((n) => document.querySelectorAll('#alarms tbody tr[data-episode]').length === n && n > 0, episodes, { timeout: 30000 });
  check('clicking it shows one alarm row per episode of the replay', true);
  check('the alarm count says so', (await page.textContent('#alarm-count')).startsWith(`${episodes} episode${episodes === 1 ? '' : 's'}`),
    await page.textContent('#alarm-count'));
  check('the title is the run', (await page.textContent('#run-id')) === runId);
  const facts = await page.textContent('#run-facts');
  check('the facts say the run comes from the run archive', /from the run archive/.test(facts), facts);
  check('an archived record offers no acknowledgement', (await page.$$('#alarms button[data-ack]')).length === 0);
  await page.waitForTimeout(500);  // a watch, if one were opened, would be asked for by now
  check('no watch was opened for the archived run', watches.length === 0, JSON.stringify(watches));

  for (const [width, height] of [[1366, 768], [1920, 1080]]) {
    await page.setViewportSize({ width, height });
    await page.waitForTimeout(400);  // charts follow the resize
    const problems = await layoutProblems(page);
    check(`nothing is clipped at ${width} px`, problems.length === 0, JSON.stringify(problems));
    await page.screenshot({ path: path.join(artifacts, `dashboard-archive-${width}.png`) });  // what the screen shows
  }
  console.log(`# screenshots: ${path.join(artifacts, 'dashboard-archive-1366.png')}, dashboard-archive-1920.png`);

  // Back to the live list: the archive's badge and the greyed boxes go with it.
  await page.uncheck('#show-archived');
  await page.waitForFunction((id) => !document.querySelector(`#session-list li[data-session="${id}"]`), sessionId, { timeout: 30000 });
  check('unticking "archive" shows the live list again', !(await page.isDisabled('#follow-newest')));
  await context.close();
}

await run(main, { timeoutMs: 240000 });
