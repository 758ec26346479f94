// The control room's screen (run by ctest as dashboard.screens): what the page says during a
// fault on a run of another circuit, and that nothing of it is cut off at 1366, 1600 and 1920 px.
//
// Real processes on loopback: hotfired (the example tenants), hotfire-dashboard, Debian's
// chromium through playwright-core. The run: `hotfire simulate` of a circuit unlike the reference
// (45 bar, a wider outlet, twice the cavity volume) with a 5 % blockage from 22 s to 30 s, and
// tests/dashboard/screens_circuit.json (two model detectors, a signal CUSUM, two redlines and a
// group). The bench streams the first 33 s of it and stops without closing the run, so the page
// shows a fault still present: alarms active, none acknowledged. What the page must say is
// computed here from `hotfire detect` on the whole recording, the simulator's labels and the
// configuration, not from the page:
// - the alarm table groups one event's alarms: those that started within 1.2 s of the labelled
//   onset are one group, those within 0.5 s of the labelled end another, each listing its alarms;
// - the header counts as active the episodes open at 33 s and as unacknowledged all of them; after
//   the operator acknowledges the onset group from its row, one AcknowledgeAlarm per alarm is in
//   hotfired's export and the count drops by the group's size;
// - each alarm row shows the configured meaning of its flag, with the raw flag name beside it;
// - the redline charts carry the configured limit lines (input charts in the channel's unit, the
//   redlines' own charts in SI);
// - a detector that sees changes, not states, is never called nominal once it has flagged;
// - at each width, no cell, badge or line is wider than its box or outside the window.
// Screenshots: <artifacts>/dashboard-screens-<width>.png.
//
// Usage: node dashboard_screens.mjs <source dir> <artifact dir> <hotfired> <hotfire> <hotfire-dashboard>
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';

import { exampleTokens, makeHarness } from './harness.mjs';

const [source, artifacts, hotfiredBin, hotfireBin, dashboardBin] = process.argv.slice(2);
if (!dashboardBin) { console.error('usage: node dashboard_screens.mjs SOURCE ARTIFACTS HOTFIRED HOTFIRE DASHBOARD'); process.exit(2); }
const { tmp, check, start, waitForFile, run } = makeHarness('hotfire-dashboard-screens-');
fs.mkdirSync(artifacts, { recursive: true });
const tokens = exampleTokens(source);
const configPath = path.join(source, 'tests/dashboard/screens_circuit.json');
const config = JSON.parse(fs.readFileSync(configPath, 'utf8'));
const CUT_S = 33;  // the bench stops streaming here, during the alarms the fault's end raised

function readCsv(file) {
  const [head, ...rows] = fs.readFileSync(file, 'utf8').trim().split('\n');
  const cols = head.split(',');
  return rows.map((r) => Object.fromEntries(r.split(',').map((v, i) => [cols[i], v])));
}

// The run, the offline truth and the part the bench streams.
function prepare() {
  const sim = path.join(tmp, 'sim');
  execFileSync(hotfireBin, ['simulate', '--quiet', '--out_dir', sim, '--seed', '7', '--duration_s', '40', '--setpoint_bar', '45',
    '--outlet_area_scale', '1.3', '--cavity_volume_m3', '0.002', '--fault', 'blockage', '--fault_size', '0.05',
    '--fault_onset_s', '22', '--fault_end_s', '30', '--stop_s', '37']);
  execFileSync(hotfireBin, ['detect', '--quiet', '--config', configPath, '--recording', path.join(sim, 'recording.csv'),
    '--out_dir', path.join(tmp, 'offline')]);
  const episodes = readCsv(path.join(tmp, 'offline/episodes.csv')).map((e) => ({
    detector: e.detector, direction: e.direction, flag: e.flag, start: Number(e.start_ns) / 1e9, end: Number(e.end_ns) / 1e9 }));
  const fault = readCsv(path.join(sim, 'labels.csv')).find((l) => l.kind === 'fault');
  const lines = fs.readFileSync(path.join(sim, 'recording.csv'), 'utf8').split('\n');
  const cut = [lines[0], ...lines.slice(1).filter((l) => l && Number(l.split(',')[0]) < CUT_S * 1e9)];
  fs.writeFileSync(path.join(tmp, 'streamed.csv'), cut.join('\n') + '\n');
  return { episodes, onset: Number(fault.start_ns) / 1e9, end: Number(fault.end_ns) / 1e9 };
}

// Everything in the run's view that could be cut off: each must fit its own box and lie inside
// the window and inside the card it belongs to.
async function layoutProblems(page) {
  return page.evaluate(() => {
    const problems = [];
    const say = (e) => `${e.tagName.toLowerCase()}${e.id ? '#' + e.id : ''}${e.className ? '.' + String(e.className).replace(/ /g, '.') : ''} "${e.textContent.trim().slice(0, 40)}"`;
    const doc = document.documentElement;
    if (doc.scrollWidth > window.innerWidth) problems.push(`page ${doc.scrollWidth} px wide in a ${window.innerWidth} px window`);
    const inside = (e, box, what) => {
      const r = e.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) return;  // not shown
      if (r.left < box.left - 0.5 || r.right > box.right + 0.5) problems.push(`${say(e)} spans ${r.left.toFixed(0)}..${r.right.toFixed(0)}, ${what} ${box.left.toFixed(0)}..${box.right.toFixed(0)}`);
    };
    const fits = (e) => { if (e.clientWidth > 0 && e.scrollWidth > e.clientWidth + 1) problems.push(`${say(e)}: ${e.scrollWidth} px of content in ${e.clientWidth} px`); };
    const win = { left: 0, right: window.innerWidth };
    const cards = [['.alarms-card', '#alarms th, #alarms td, #alarms button, #alarms .meaning, #alarm-count'],
      ['.lanes-card', '#status td, .legend, #lanes canvas'], ['.run-head', '.run-title, .count-badge, #run-facts .fact, #run-state'],
      ['section.view', '#verdict, .toolbar > *, .chart']];
    for (const [card, parts] of cards) {
      const box = document.querySelector(card);
      fits(box);
      inside(box, win, 'the window');
      for (const e of document.querySelectorAll(parts)) { fits(e); inside(e, box.getBoundingClientRect(), card); inside(e, win, 'the window'); }
    }
    const scroll = document.querySelector('.alarms-scroll');
    if (scroll.scrollWidth > scroll.clientWidth + 1) problems.push(`the alarm table needs ${scroll.scrollWidth} px in ${scroll.clientWidth} px (a column hidden behind the scroll bar)`);
    return problems;
  });
}

const headerCounts = (page) => page.evaluate(() => ({
  active: Number(document.querySelector('#count-active').dataset.count), activeText: document.querySelector('#count-active').textContent,
  unacked: Number(document.querySelector('#count-unacked').dataset.count), unackedText: document.querySelector('#count-unacked').textContent }));

async function main() {
  const { episodes, onset, end } = prepare();
  console.log(`# offline: ${episodes.length} episodes; blockage ${onset}..${end} s; streamed to ${CUT_S} s`);
  // What the page must show at the cut, from the offline episodes. The cut is chosen clear of
  // any start or end (the merge gaps, 0.5 s and 1 s, would otherwise make "open" ambiguous).
  check('no episode starts or ends within 1.5 s before the cut', !episodes.some((e) =>
    (e.start > CUT_S - 1.5 && e.start <= CUT_S) || (e.end > CUT_S - 1.5 && e.end <= CUT_S)), JSON.stringify(episodes));
  const raised = episodes.filter((e) => e.start < CUT_S);
  const active = raised.filter((e) => e.end > CUT_S);
  const key = (e) => `${e.detector}/${e.direction}@${e.start.toFixed(3)}`;
  const onsetEvent = raised.filter((e) => e.start >= onset && e.start <= onset + 1.2).map(key).sort();
  const endEvent = raised.filter((e) => Math.abs(e.start - end) <= 0.5).map(key).sort();
  check('the blockage raises alarms of at least four detectors at its onset and three at its end (else the grouping proves little)',
    new Set(onsetEvent.map((k) => k.split('/')[0])).size >= 4 && endEvent.length >= 3, JSON.stringify({ onsetEvent, endEvent }));
  check('every alarm belongs to one of the two events', onsetEvent.length + endEvent.length === raised.length);

  const hotfired = start(hotfiredBin, ['--listen=127.0.0.1:0', '--metrics_listen=', `--port_file=${tmp}/hotfired.port`,
    `--tenants=${path.join(source, 'deploy/tenants.example.json')}`, '--replay_buffer_samples=100000', '--drain_timeout_s=1'], 'hotfired');
  const grpcPort = await waitForFile(`${tmp}/hotfired.port`, hotfired, 'hotfired');
  const dashboard = start(dashboardBin, ['--listen=127.0.0.1:0', `--port_file=${tmp}/dashboard.port`, `--hotfired=127.0.0.1:${grpcPort}`], 'dashboard');
  const url = `http://127.0.0.1:${await waitForFile(`${tmp}/dashboard.port`, dashboard, 'dashboard')}/`;

  const runId = `screens-${Date.now()}`;
  execFileSync(hotfireBin, ['replay', '--server', `127.0.0.1:${grpcPort}`, '--recording', path.join(tmp, 'streamed.csv'),
    '--config', configPath, '--run_id', runId, '--speed', '0', '--batch_samples', '1000', '--progress', 'never', '--quiet',
    '--close=false', '--bench', 'other-circuit', '--operator_name', 'screens test'], { env: { ...process.env, HOTFIRE_TOKEN: tokens['mascotte/writer'] } });

  const context = await chromium.launchPersistentContext(path.join(tmp, 'chromium-profile'), {
    executablePath: '/usr/bin/chromium', headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1366, height: 768 },
  });
  const page = context.pages()[0] || await context.newPage();
  page.on('pageerror', (e) => check('no script error on the page', false, String(e)));
  await page.goto(url);
  await page.fill('#token', tokens['mascotte/operator']);
  await page.click('#login-form button[type=submit]');
  await page.waitForSelector('#app:not([hidden])');
  await page.waitForFunction((id) => document.querySelector('#run-id').textContent === id, runId, { timeout: 30000 });
  await page.waitForFunction((n) => {
    const r = window.hotfireDashboard.run();
    return r && r.episodes.size === n && r.lastT > 32.9;
  }, raised.length, { timeout: 30000 });
  check('the page followed the run and holds its alarms', true);
  const pageEps = await page.evaluate(() => [...window.hotfireDashboard.run().episodes.values()]);
  const idOf = new Map(pageEps.map((e) => [key({ detector: e.detector_name, direction: e.direction, start: e.start }), e.id]));
  check('the page\'s alarms are detect\'s', raised.every((e) => idOf.has(key(e))), JSON.stringify([...idOf.keys()]));

  // The header: active and unacknowledged, counted apart.
  await page.waitForFunction((n) => document.querySelector('#count-active').dataset.count === String(n), active.length, { timeout: 10000 }).catch(() => {});
  let counts = await headerCounts(page);
  check(`the header counts ${active.length} active alarms, in words`, counts.active === active.length &&
    counts.activeText === `${active.length} alarms active`, JSON.stringify(counts));
  check(`the header counts ${raised.length} unacknowledged alarms, in words`, counts.unacked === raised.length &&
    counts.unackedText === `${raised.length} unacknowledged`, JSON.stringify(counts));

  const title = await page.title();
  check('the browser tab says it too', title.startsWith(`⚠ ${active.length} active · ${raised.length} unacknowledged · ${runId}`), title);

  // One row per event, expandable to its alarms.
  const groups = await page.$$eval('#alarms tr.group', (trs) => trs.map((tr) => ({
    id: tr.dataset.group, members: tr.dataset.members.split(',').map(Number), text: tr.textContent })));
  const keyOfId = new Map([...idOf].map(([k, id]) => [id, k]));
  const groupKeys = groups.map((g) => g.members.map((id) => keyOfId.get(id)).sort());
  check('the alarm table has one group row per event', groups.length === 2, JSON.stringify(groups));
  check('the onset\'s alarms are one group', groupKeys.some((g) => JSON.stringify(g) === JSON.stringify(onsetEvent)), JSON.stringify({ groupKeys, onsetEvent }));
  check('the end\'s alarms are one group', groupKeys.some((g) => JSON.stringify(g) === JSON.stringify(endEvent)), JSON.stringify({ groupKeys, endEvent }));
  const onsetGroup = groups.find((g) => g.members.length === onsetEvent.length) || groups[0];
  const onsetDetectors = new Set(onsetEvent.map((k) => k.split('/')[0]));
  check('the group row names the event\'s detectors', onsetGroup.text.includes(`one event, ${onsetDetectors.size} detectors`) &&
    [...onsetDetectors].every((d) => onsetGroup.text.includes(d)), onsetGroup.text);
  const hiddenBefore = await page.$$eval(`#alarms tr[data-member-of="${onsetGroup.id}"]`, (trs) => trs.map((tr) => tr.hidden));
  await page.click(`button[data-expand="${onsetGroup.id}"]`);
  const hiddenAfter = await page.$$eval(`#alarms tr[data-member-of="${onsetGroup.id}"]`, (trs) => trs.map((tr) => tr.hidden));
  check('a group is collapsed at first and expands to its alarms', hiddenBefore.length === onsetEvent.length &&
    hiddenBefore.every((h) => h) && hiddenAfter.every((h) => !h), JSON.stringify({ hiddenBefore, hiddenAfter }));
  for (const g of groups) if (g.id !== onsetGroup.id) await page.click(`button[data-expand="${g.id}"]`);

  // Meanings, with the raw flag names kept at hand.
  const meaningOf = (det, dir) => config.detectors.find((d) => d.name === det)[`${dir}_meaning`];
  const rows = await page.$$eval('#alarms tr[data-episode]', (trs) => trs.map((tr) => ({
    id: Number(tr.dataset.episode), what: tr.querySelector('td.what').textContent,
    raw: (tr.querySelector('td.what small.raw') || {}).textContent, title: tr.querySelector('td.what .meaning').title })));
  for (const e of raised) {
    const row = rows.find((r) => r.id === idOf.get(key(e)));
    const meaning = meaningOf(e.detector, e.direction);
    check(`${e.detector}'s ${e.flag} reads "${meaning}", its flag name beside it`, row && row.what.includes(meaning) &&
      row.raw === e.flag && row.title.includes(e.flag), JSON.stringify(row));
  }

  // The redlines' limit lines, as configured.
  const charts = await page.evaluate(() => window.hotfireDashboard.charts());
  for (const d of config.detectors.filter((x) => x.redline)) {
    const ch = d.redline.channel;
    const input = charts.find((c) => c.title.split(', ').includes(ch));
    const own = charts.find((c) => c.title.startsWith(`${d.name} ·`));
    for (const side of ['low', 'high']) {
      // The channels are in SI units (Pa, kg/s): both charts plot the configured number.
      const want = d.redline[side];
      const on = (c) => c && c.limits.some((l) => l.detector === d.name && l.side === side && l.value === want &&
        l.plotted.length === 1 && l.plotted[0] === want) && c.series.includes(`${d.name} ${side} limit`);
      check(`the ${ch} input chart draws ${d.name}'s ${side} limit ${want}`, on(input), JSON.stringify(input));
      check(`${d.name}'s own chart draws its ${side} limit ${want}`, on(own), JSON.stringify(own));
    }
  }
  const limitAttrs = await page.$$eval('.chart[data-limits]', (cs) => cs.map((c) => c.dataset.limits));
  check('the limit lines are named on their charts', limitAttrs.some((a) => a.includes('p_out_redline low 3360000')), JSON.stringify(limitAttrs));

  // Fault present, change detected, nominal: the right words for each detector.
  const evidence = await page.evaluate(() => window.hotfireDashboard.run().session.detectors.map((d) => [d.name, d.evidence]));
  const evidenceOf = Object.fromEntries(evidence);
  const status = await page.$$eval('#status tr', (trs) => trs.map((tr) => ({ name: tr.dataset.detector, status: tr.dataset.status,
    condition: tr.dataset.condition, text: tr.textContent, color: getComputedStyle(tr.querySelector('td.st')).color })));
  const greens = await page.evaluate(() => { const s = getComputedStyle(document.body); return [s.getPropertyValue('--live').trim(), s.getPropertyValue('--ok').trim()]; });
  const toRgb = (hex) => `rgb(${parseInt(hex.slice(1, 3), 16)}, ${parseInt(hex.slice(3, 5), 16)}, ${parseInt(hex.slice(5, 7), 16)})`;
  for (const det of config.detectors.map((d) => d.name)) {
    const st = status.find((s) => s.name === det);
    const flaggedNow = active.filter((e) => e.detector === det);
    const flaggedBefore = raised.filter((e) => e.detector === det);
    let ok;
    if (flaggedNow.length) ok = st.condition === (evidenceOf[det] === 'change' ? 'change' : 'fault') &&
      st.text.includes(evidenceOf[det] === 'change' ? 'CHANGE DETECTED' : 'FAULT PRESENT');
    else if (flaggedBefore.length && evidenceOf[det] === 'change') ok = st.condition === 'caution' && /a fault may persist/.test(st.text) &&
      !/nominal|no change/.test(st.text) && !greens.map(toRgb).includes(st.color);
    else ok = st.condition === 'ok' && /nominal/.test(st.text);
    check(`${det} (${evidenceOf[det]}) is described as ${flaggedNow.length ? 'flagged' : flaggedBefore.length ? 'flagged before' : 'nominal'}`, ok, JSON.stringify(st));
  }
  check('some detector sees changes, not states, and is quiet after flagging (else the caution case is untested)',
    config.detectors.some((d) => evidenceOf[d.name] === 'change' && raised.some((e) => e.detector === d.name) && !active.some((e) => e.detector === d.name)));
  const verdict = await page.evaluate(() => ({ kind: document.querySelector('#verdict').dataset.verdict, text: document.querySelector('#verdict').textContent }));
  const faultNow = active.filter((e) => evidenceOf[e.detector] !== 'change');
  check('the verdict line says a fault is present and what it means', verdict.kind === 'fault' && /FAULT PRESENT/.test(verdict.text) &&
    faultNow.every((e) => verdict.text.includes(meaningOf(e.detector, e.direction))) && !/no fault|nominal/i.test(verdict.text), JSON.stringify(verdict));

  // Nothing cut off, at each width.
  for (const [width, height] of [[1366, 768], [1600, 900], [1920, 1080]]) {
    await page.setViewportSize({ width, height });
    await page.waitForTimeout(400);  // charts follow the resize
    const problems = await layoutProblems(page);
    check(`nothing is clipped at ${width} px`, problems.length === 0, JSON.stringify(problems));
    // The lanes are a canvas: the page reports each state name it wrote and the span it names.
    const labels = await page.evaluate(() => window.hotfireDashboard.laneLabels());
    const cut = labels.filter((l) => l.left < l.spanLeft || l.right > l.spanRight);
    check(`every state name on the lanes fits its span at ${width} px (the disarmed start-up is named)`,
      cut.length === 0 && labels.some((l) => l.text === 'disarmed'), JSON.stringify(labels));
    await page.screenshot({ path: path.join(artifacts, `dashboard-screens-${width}.png`) });
  }

  // A wall display (every font larger) at 1920 px, as a control room shows it.
  await page.selectOption('#size', 'size-wall');
  await page.waitForTimeout(400);
  const wall = await layoutProblems(page);
  check('nothing is clipped on a wall display at 1920 px', wall.length === 0, JSON.stringify(wall));
  await page.screenshot({ path: path.join(artifacts, 'dashboard-screens-1920-wall.png') });
  await page.selectOption('#size', 'size-laptop');
  for (const g of groups) if (!(await page.$eval(`#alarms tr[data-group="${g.id}"]`, (tr) => tr.getAttribute('aria-expanded') === 'true'))) {
    await page.click(`button[data-expand="${g.id}"]`);
  }

  // The operator acknowledges the onset's event from its row: one record per alarm.
  await page.click(`button[data-ack-group="${onsetGroup.id}"]`);
  await page.fill('#ack-by', 'R. Operator');
  await page.fill('#ack-note', 'blockage, bench informed');
  await page.click('#ack-submit');
  const left = raised.length - onsetEvent.length;
  await page.waitForFunction((n) => document.querySelector('#count-unacked').dataset.count === String(n), left, { timeout: 30000 }).catch(() => {});
  counts = await headerCounts(page);
  check(`after acknowledging the onset's ${onsetEvent.length} alarms, ${left} are unacknowledged`, counts.unacked === left &&
    counts.unackedText === `${left} unacknowledged` && counts.active === active.length, JSON.stringify(counts));
  const groupAck = await page.textContent(`#alarms tr[data-group="${onsetGroup.id}"] td.ack`);
  check('the group row says all its alarms are acknowledged', groupAck.includes(`all ${onsetEvent.length} acknowledged`), groupAck);
  const sessionId = await page.evaluate(() => window.hotfireDashboard.run().session.session_id);
  execFileSync(hotfireBin, ['sessions', 'export', '--server', `127.0.0.1:${grpcPort}`, '--token', tokens['mascotte/viewer'],
    '--session', sessionId, '--out_dir', path.join(tmp, 'export')]);
  const exported = JSON.parse(fs.readFileSync(path.join(tmp, 'export/export.json'), 'utf8'));
  const acks = JSON.stringify(exported).match(/"acknowledged_by":\s*"R\. Operator"/g) || [];
  const wanted = onsetGroup.members.slice().sort((a, b) => a - b);
  const ackedIds = findAcknowledgedIds(exported).sort((a, b) => a - b);
  check('hotfired recorded one acknowledgement per alarm of the group, with the name', acks.length === onsetEvent.length &&
    JSON.stringify(ackedIds) === JSON.stringify(wanted), JSON.stringify({ acks: acks.length, ackedIds, wanted }));
  await page.setViewportSize({ width: 1600, height: 900 });
  await page.waitForTimeout(300);
  const problems = await layoutProblems(page);
  check('nothing is clipped at 1600 px with acknowledged rows', problems.length === 0, JSON.stringify(problems));
  await page.screenshot({ path: path.join(artifacts, 'dashboard-screens-acknowledged.png') });
  await page.screenshot({ path: path.join(artifacts, 'dashboard-screens-full.png'), fullPage: true });  // every chart
  console.log(`# screenshots: ${path.join(artifacts, 'dashboard-screens-*.png')}`);
  await context.close();
}

// The episode ids that acknowledged events in an export refer to, wherever the export keeps them.
function findAcknowledgedIds(value) {
  const out = [];
  const walk = (v) => {
    if (Array.isArray(v)) { v.forEach(walk); return; }
    if (v && typeof v === 'object') {
      const kind = String(v.kind || '');
      if (/ACKNOWLEDGED/i.test(kind) && v.episode_event_id != null) out.push(Number(v.episode_event_id));
      else Object.values(v).forEach(walk);
    }
  };
  walk(value);
  return out;
}

await run(main, { timeoutMs: 120000 });
