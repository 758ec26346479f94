// The Hotfire dashboard page. Talks only to hotfire-dashboard (same origin): /api/* for login,
// the session list and acknowledgements, and one EventSource per followed run, whose events
// (session, outputs, changes, alarm, notice, end, reset) are documented in docs/dashboard.md.
// Times on the charts are seconds since the run's T0; the cursor readout adds the UTC time.
'use strict';

const STATE_LABEL = {
  warming_up: 'warming up', calibrating: 'calibrating', monitoring: 'monitoring',
  disarmed: 'disarmed', input_invalid: 'input invalid', unknown: 'no data',
};
const FLAG_S1 = 1, FLAG_S2 = 2;
const STALL_MS = 3000;  // an open run with no data for this long is drawn as stalled

const $ = (id) => document.getElementById(id);
const el = (tag, attrs = {}, ...children) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v; else if (k === 'text') e.textContent = v; else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
};

const ui = {
  me: null,
  sessions: [],
  selected: null,       // {backend, session_id, archived}
  run: null,            // the followed run's data, see newRun()
  es: null,
  viewSeq: 0,           // counts the views shown; an answer for an earlier one is dropped
  listSeq: 0,           // the same for session lists (the archive box toggled meanwhile)
  charts: [],
  lanes: null,
  follow: true,
  windowS: 0,           // 0: whole run
  syncing: false,
  drawPending: false,
};

function css(name) { return getComputedStyle(document.body).getPropertyValue(name).trim(); }
function fontPx() { return parseFloat(getComputedStyle(document.body).fontSize) || 15; }

async function api(path, options = {}) {
  const init = { credentials: 'same-origin', ...options };
  if (options.body !== undefined) {
    init.method = 'POST';
    init.headers = { 'Content-Type': 'application/json', 'X-Hotfire-Dashboard': '1' };
    init.body = JSON.stringify(options.body);
  }
  const r = await fetch(path, init);
  let data = {};
  try { data = await r.json(); } catch (e) { /* empty body */ }
  if (!r.ok) { const err = new Error(data.error || `${r.status} ${r.statusText}`); err.status = r.status; throw err; }
  return data;
}

// ---------------------------------------------------------------------------------------------
// Formatting

function fmtSi(v, digits = 3) {
  if (v == null || !isFinite(v)) return '–';
  const a = Math.abs(v);
  if (a === 0) return '0';
  const prefixes = [[1e9, 'G'], [1e6, 'M'], [1e3, 'k'], [1, ''], [1e-3, 'm'], [1e-6, 'µ'], [1e-9, 'n']];
  for (const [f, p] of prefixes) {
    if (a >= f * 0.9995) {
      let t = (v / f).toPrecision(digits);
      if (t.includes('.') && !t.includes('e')) t = t.replace(/0+$/, '').replace(/\.$/, '');
      return t + p;
    }
  }
  return v.toExponential(2);
}
function fmtS(t) { return t == null ? '–' : `${t.toFixed(t < 100 ? 2 : 1)} s`; }
function utcAt(t) {
  const run = ui.run;
  if (!run || run.t0Ms == null || t == null) return '';
  return new Date(run.t0Ms + t * 1000).toISOString().replace('T', ' ').replace('Z', ' UTC');
}
function unitLabel(u) { return u ? `[${u}]` : ''; }

// ---------------------------------------------------------------------------------------------
// Login

async function showLogin(message) {
  closeWatch();
  ui.me = null;
  $('app').hidden = true; $('who').hidden = true; $('logout').hidden = true;
  $('login').hidden = false;
  $('login-error').textContent = message || '';
  $('token').focus();
}

async function showApp(me) {
  ui.me = me;
  $('login').hidden = true; $('app').hidden = false; $('logout').hidden = false;
  $('who').hidden = false;
  $('who').innerHTML = '';
  $('who').append('tenant ', el('b', { text: me.tenant }), ' · ', el('b', { text: me.role }));
  await refreshSessions();
}

$('login-form').addEventListener('submit', async (ev) => {
  ev.preventDefault();
  const token = $('token').value;
  $('login-error').textContent = '';
  try {
    await api('/api/login', { body: { token } });
    $('token').value = '';
    await showApp(await api('/api/me'));
  } catch (e) {
    $('login-error').textContent = e.message;
  }
});

$('logout').addEventListener('click', async () => {
  try { await api('/api/logout', { body: {} }); } catch (e) { /* gone anyway */ }
  ui.selected = null;
  showLogin('Logged out.');
});

// ---------------------------------------------------------------------------------------------
// Session list

function archiveMode() { return $('show-archived').checked; }

async function refreshSessions() {
  if (!ui.me) return;
  const seq = ++ui.listSeq;
  const archived = archiveMode();
  try {
    const query = archived ? 'archived=1' : `closed=${$('show-closed').checked ? 1 : 0}`;
    const data = await api(`/api/sessions?${query}`);
    if (seq !== ui.listSeq) return;  // a newer list was asked for (the archive box changed)
    ui.sessions = data.sessions;
    // Each line names the instance and what is wrong with it ("unreachable (...)", "keeps no
    // run archive (...)"), worded by the dashboard (ListingErrorText).
    $('sessions-error').textContent = data.errors.join('; ');
    $('sessions-note').textContent = archived && data.truncated
      ? 'Only the newest archived runs are listed (100 per instance); older ones: hotfire sessions list --archived.' : '';
    renderSessions();
    autoSelect();
  } catch (e) {
    if (seq !== ui.listSeq) return;
    if (e.status === 401) return showLogin('Your login expired; log in again.');
    $('sessions-error').textContent = e.message;
  }
}

function sameSession(a, b) { return a && b && a.backend === b.backend && a.session_id === b.session_id; }

function renderSessions() {
  const list = $('session-list');
  list.innerHTML = '';
  const multi = ui.me && ui.me.backends && ui.me.backends.length > 1;
  for (const s of ui.sessions) {
    const li = el('li', { 'data-session': s.session_id, 'data-state': s.state, 'data-archived': String(!!s.archived) });
    if (sameSession(s, ui.selected)) li.classList.add('selected');
    const created = s.create_time ? s.create_time.replace('T', ' ').slice(0, 19) : '';
    const rid = el('div', { class: 'rid', text: s.run_id }, ' ', el('span', { class: `badge ${s.state}`, text: s.state === 'open' ? 'live' : s.state }));
    if (s.archived) rid.append(' ', el('span', { class: 'badge archived', text: 'archived' }));
    li.append(rid);
    const meta = `${created} UTC · ${s.samples_processed.toLocaleString()} samples · ${s.alarms_raised} alarm${s.alarms_raised === 1 ? '' : 's'}`;
    li.append(el('div', { class: 'meta', text: meta + (multi ? ` · ${ui.me.backends[s.backend]}` : '') }));
    li.addEventListener('click', () => { $('follow-newest').checked = false; select(s); });
    list.append(li);
  }
  if (!ui.sessions.length) list.append(el('li', { class: 'meta', text: archiveMode() ? 'No archived runs.' : 'No runs yet.' }));
}

function autoSelect() {
  // The archive holds no live run: following the newest live one would leave the archive view.
  if (!$('follow-newest').checked || archiveMode()) return;
  const newest = ui.sessions.find((s) => s.state === 'open');
  if (newest && !sameSession(newest, ui.selected)) select(newest);
}

$('show-closed').addEventListener('change', refreshSessions);
$('follow-newest').addEventListener('change', autoSelect);
$('show-archived').addEventListener('change', () => {
  // "recent" and "follow newest live" are about the live list: greyed out while the archive shows.
  $('show-closed').disabled = $('follow-newest').disabled = archiveMode();
  ui.sessions = [];
  renderSessions();
  refreshSessions();
});

// ---------------------------------------------------------------------------------------------
// Following one run

function newRun(session) {
  return {
    session, t0Ms: null, sampleRate: 1000,
    t: [], inputs: [], det: [],
    changes: [],        // per detector: [{t, flags, state}], exact, in order
    episodes: new Map(), // RAISED id -> episode
    lastT: null, lastDataWall: Date.now(), ended: null, notices: [],
  };
}

function select(s) {
  ui.selected = { backend: s.backend, session_id: s.session_id, archived: !!s.archived };
  renderSessions();
  if (s.archived) openRecord(); else openWatch(true);
}

// Ends the view shown (its watch, or a record still loading).
function closeWatch() {
  ui.viewSeq++;
  if (ui.es) { ui.es.close(); ui.es = null; }
}

// A run from the archive may be gone from hotfired's live registry, where a watch would fail
// (NOT_FOUND): its record is read at once, from ExportSession, which falls back to the archive.
function openRecord() {
  closeWatch();
  if (!ui.selected) return;
  ui.run = null; destroyCharts();
  $('empty').hidden = true; $('run').hidden = false;
  loadRecord(ui.viewSeq);
}

function openWatch(fresh) {
  closeWatch();
  if (!ui.selected) return;
  if (fresh) { ui.run = null; destroyCharts(); }
  $('empty').hidden = true; $('run').hidden = false;
  const q = `backend=${ui.selected.backend}&session=${encodeURIComponent(ui.selected.session_id)}`;
  const es = new EventSource(`/api/watch?${q}`);
  ui.es = es;
  const on = (type, fn) => es.addEventListener(type, (ev) => { if (ui.es === es) fn(JSON.parse(ev.data)); });
  on('reset', () => { ui.run = null; destroyCharts(); });
  on('session', onSession);
  on('outputs', onOutputs);
  on('changes', onChanges);
  on('alarm', onAlarm);
  on('notice', (n) => { if (ui.run) { ui.run.notices.push(n); renderHeader(); } });
  on('end', (e) => {
    es.close();
    if (!ui.run && e.code === 'FAILED_PRECONDITION') return loadRecord(ui.viewSeq);  // a closed run
    if (!ui.run) return;
    ui.run.ended = e;
    renderAll();
    // hotfired ended the watch while the run is still open (a restart, a drop): start over.
    if (ui.run.session.state === 'open' && e.code !== 'OK') setTimeout(() => { if (ui.es === es) openWatch(true); }, 3000);
  });
  es.onerror = async () => {
    if (es.readyState === EventSource.CLOSED && ui.es === es) {
      try { await api('/api/me'); setTimeout(() => { if (ui.es === es) openWatch(true); }, 3000); } catch (e) {
        if (e.status === 401) showLogin('Your login expired; log in again.');
      }
    }
  };
}

// A closed or archived run cannot be watched: its record (configuration and alarm events) is
// shown instead. `seq` is the view it is for (ui.viewSeq).
async function loadRecord(seq) {
  const sel = ui.selected;
  try {
    const rec = await api(`/api/alarms?backend=${sel.backend}&session=${encodeURIComponent(sel.session_id)}`);
    if (ui.viewSeq !== seq) return;
    onSession(rec.session);
    for (const a of rec.alarms) onAlarm(a);
    ui.run.ended = { code: 'OK', message: '' };
    ui.run.closedRecord = true;
    // The export is the one stored at archiving, byte for byte: it does not say it came from the
    // archive, the list entry it was opened from does.
    ui.run.archived = sel.archived;
    renderAll();
  } catch (e) {
    if (ui.viewSeq !== seq) return;
    $('run-facts').textContent = e.message;
  }
}

function onSession(s) {
  if (!ui.run) {
    ui.run = newRun(s);
    ui.run.det = s.detectors.map(() => ({ rmin: [], rmax: [], dpos: [], dneg: [], s1: [], s2: [], thr: [], mon: [] }));
    ui.run.inputs = s.channels.map(() => ({ min: [], max: [] }));
    ui.run.changes = s.detectors.map(() => []);
    buildCharts();
  }
  if (ui.run.session.state !== s.state) refreshSessions();
  ui.run.session = s;
  ui.run.t0Ms = s.t0_utc_ms;
  ui.run.sampleRate = s.sample_rate_hz;
  renderAll();
}

function onOutputs(o) {
  const run = ui.run;
  if (!run) return;
  for (let i = 0; i < o.t_start.length; i++) {
    run.t.push((o.t_start[i] + o.t_end[i]) / 2);
    o.detectors.forEach((d, k) => {
      const D = run.det[k];
      if (!D) return;
      const lambda = run.session.detectors[k].threshold_factor;
      D.rmin.push(d.residual_min[i]); D.rmax.push(d.residual_max[i]);
      D.dpos.push(d.delta[i]); D.dneg.push(d.delta[i] == null ? null : -d.delta[i]);
      D.s1.push(d.s1[i]); D.s2.push(d.s2[i]);
      D.thr.push(lambda == null || d.delta[i] == null ? null : lambda * d.delta[i]);
      D.mon.push(d.state[i] === 'monitoring');
    });
    o.inputs.forEach((e, c) => { if (run.inputs[c]) { run.inputs[c].min.push(e.min[i]); run.inputs[c].max.push(e.max[i]); } });
  }
  if (o.t_end.length) run.lastT = Math.max(run.lastT ?? -Infinity, o.t_end[o.t_end.length - 1]);
  run.lastDataWall = Date.now();
  scheduleDraw();
}

function onChanges(c) {
  const run = ui.run;
  if (!run) return;
  for (const ch of c.changes) {
    const list = run.changes[ch.detector];
    if (!list) continue;
    const last = list[list.length - 1];
    if (!last || last.flags !== ch.flags || last.state !== ch.state) list.push({ t: ch.t, flags: ch.flags, state: ch.state });
  }
  run.lastDataWall = Date.now();
  scheduleDraw();
}

function onAlarm(a) {
  const run = ui.run;
  if (!run) return;
  if (a.kind === 'raised') {
    run.episodes.set(a.id, { id: a.id, detector: a.detector, detector_name: a.detector_name, direction: a.direction,
      flag: a.flag, start: a.start, end: null, decided: a.decided, time: a.time, acks: [] });
  } else {
    const ep = run.episodes.get(a.episode_event_id);
    if (!ep) return;
    if (a.kind === 'cleared') ep.end = a.end;
    if (a.kind === 'acknowledged' && !ep.acks.some((k) => k.id === a.id)) ep.acks.push({ id: a.id, by: a.acknowledged_by, note: a.note, time: a.time });
  }
  renderAlarms();
  renderHeader();
}

// ---------------------------------------------------------------------------------------------
// What a detector is doing now: never a blank that reads as "all clear".

function detectorStatus(k) {
  const run = ui.run;
  const list = run.changes[k] || [];
  const last = list[list.length - 1];
  const open = run.session.state === 'open';
  const stalled = open && Date.now() - run.lastDataWall > STALL_MS;
  // A run's record (closed, archived) has no samples: it has ended, not "no data yet".
  if (!open) return { status: 'ended', text: `RUN ${run.session.state.toUpperCase()} — not monitoring` };
  if (!last) return { status: 'off', text: 'NO DATA YET — not monitoring' };
  if (stalled) return { status: 'stalled', text: `STREAM STALLED — no data for ${Math.round((Date.now() - run.lastDataWall) / 1000)} s` };
  if (last.state !== 'monitoring') return { status: 'off', text: `NOT MONITORING — ${STATE_LABEL[last.state] || last.state}` };
  const info = run.session.detectors[k];
  // A detector whose references learn what it flags sees changes (edges), not states: its flag
  // means "a change was detected", and its silence afterwards is not "no fault".
  const changeOnly = info.evidence === 'change';
  const what = changeOnly ? 'CHANGE DETECTED' : 'FAULT PRESENT';
  if (last.flags & FLAG_S1) return { status: 'alarm', text: `${what} ▲ ${info.s1_meaning || info.s1_flag || 'S1'}` };
  if (last.flags & FLAG_S2) return { status: 'alarm', text: `${what} ▼ ${info.s2_meaning || info.s2_flag || 'S2'}` };
  // The flag can drop inside an episode's merge gap: the episode is still open, so say so.
  const openEpisode = [...run.episodes.values()].find((e) => e.detector === k && e.end == null);
  if (openEpisode) return { status: 'alarm', text: `ALARM OPEN — ${openEpisode.flag} since ${openEpisode.start.toFixed(2)} s (flag down now)` };
  if (changeOnly) {
    const lastEpisode = [...run.episodes.values()].filter((e) => e.detector === k).pop();
    if (lastEpisode) return { status: 'caution', text: `change seen at ${lastEpisode.start.toFixed(2)} s — sees changes, not states: a fault may persist` };
    return { status: 'ok', text: 'monitoring — no change seen (sees changes, not states)' };
  }
  return { status: 'ok', text: 'monitoring — nominal' };
}

// [{start, end, flags, state}] per detector, from the exact changes; the last runs to the newest data.
function intervals(k) {
  const run = ui.run;
  const list = run.changes[k] || [];
  const out = [];
  for (let i = 0; i < list.length; i++) {
    const end = i + 1 < list.length ? list[i + 1].t : (run.lastT ?? list[i].t);
    out.push({ start: list[i].t, end, flags: list[i].flags, state: list[i].state });
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Charts (uPlot), all on one time axis

function axisCommon(label) {
  const f = fontPx();
  return {
    stroke: css('--text'), grid: { stroke: css('--line'), width: 1 }, ticks: { stroke: css('--line') },
    font: `${Math.round(f * 0.8)}px system-ui, sans-serif`, labelFont: `${Math.round(f * 0.8)}px system-ui, sans-serif`,
    label, labelSize: Math.round(f * 1.3),
  };
}

function xAxis() {
  return { ...axisCommon('time since T0 [s]'), values: (u, splits) => splits.map((v) => String(+v.toFixed(3))) };
}

function yAxis(unit, title) {
  return { ...axisCommon(`${title} ${unitLabel(unit)}`), size: Math.round(fontPx() * 4.6),
    values: (u, splits) => splits.map((v) => fmtSi(v)) };
}

function chartWidth(container) { return Math.max(300, container.clientWidth - 16); }

function syncHooks() {
  return {
    setSelect: [(u) => {
      if (u.select.width > 2) {
        const min = u.posToVal(u.select.left, 'x'), max = u.posToVal(u.select.left + u.select.width, 'x');
        setFollow(false);
        setX(min, max);
      }
      u.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
    }],
    setCursor: [(u) => {
      const i = u.cursor.idx;
      const t = i == null ? null : u.data[0][i];
      $('cursor-time').textContent = t == null ? '' : `T+${t.toFixed(3)} s · ${utcAt(t)}`;
    }],
  };
}

function makeChart(container, title, note, series, bands, unit, yTitle, height, detector) {
  const box = el('div', { class: 'chart' });
  box.append(el('h4', { text: title }, el('span', { class: 'quiet', text: note ? `  ${note}` : '' })));
  container.append(box);
  const opts = {
    width: chartWidth(box), height,
    cursor: { sync: { key: 'hotfire-x', setSeries: false }, drag: { x: true, y: false, setScale: false } },
    select: { show: true },
    scales: { x: { time: false } },
    legend: { live: true },
    axes: [xAxis(), yAxis(unit, yTitle)],
    series: [{ label: 't', value: (u, v) => (v == null ? '–' : `T+${v.toFixed(3)} s`) },
      ...series.map((s) => ({ value: (u, v) => fmtSi(v, 4), width: 1.6, spanGaps: false, ...s }))],
    bands,
    hooks: { ...syncHooks(), ...(detector == null ? {} : { drawClear: [(u) => shadeNotMonitoring(u, detector)] }) },
  };
  const u = new uPlot(opts, [[], ...series.map(() => [])], box);
  attachPanZoom(u);
  return u;
}

const CHANNEL_COLORS = ['#4fc3f7', '#ffb74d', '#81c784', '#ce93d8', '#f48fb1', '#fff176', '#80cbc4', '#bcaaa4'];

function buildCharts() {
  destroyCharts();
  const run = ui.run;
  const s = run.session;
  const big = document.body.classList.contains('size-wall');
  const h = big ? 300 : 200;
  const contrast = document.body.classList.contains('theme-contrast');
  const lw = contrast ? 2.4 : 1.6;
  // Inputs, one chart per unit (pressures together, flows, temperatures).
  const byUnit = new Map();
  s.channels.forEach((c, i) => { if (!byUnit.has(c.unit)) byUnit.set(c.unit, []); byUnit.get(c.unit).push(i); });
  for (const [unit, idx] of byUnit) {
    const series = [], bands = [];
    idx.forEach((c, j) => {
      const color = CHANNEL_COLORS[c % CHANNEL_COLORS.length];
      series.push({ label: `${s.channels[c].name} max`, stroke: color, width: lw });
      series.push({ label: `${s.channels[c].name} min`, stroke: color, width: lw });
      bands.push({ series: [1 + 2 * j, 2 + 2 * j], fill: color + '55' });
    });
    const u = makeChart($('inputs'), s.channels.filter((c, i) => idx.includes(i)).map((c) => c.name).join(', '),
      'min/max per point, as the bench sent them', series, bands, unit, 'value', h);
    u._feed = () => [run.t, ...idx.flatMap((c) => [run.inputs[c].max, run.inputs[c].min])];
    ui.charts.push(u);
  }
  // Per detector: residual within ±δ; then S1, S2 against λ·δ.
  s.detectors.forEach((d, k) => {
    const D = run.det[k];
    const resSeries = [
      { label: 'residual max', stroke: '#4fc3f7', width: lw },
      { label: 'residual min', stroke: '#4fc3f7', width: lw },
    ];
    const resBands = [{ series: [1, 2], fill: '#4fc3f766' }];
    const hasDelta = d.threshold_factor != null;  // redlines and groups have no δ and no CUSUM
    if (hasDelta) {
      resSeries.push({ label: '+δ', stroke: css('--muted'), dash: [6, 4], width: lw });
      resSeries.push({ label: '−δ', stroke: css('--muted'), dash: [6, 4], width: lw });
      resBands.push({ series: [3, 4], fill: '#8b98a51a' });
    }
    const ru = makeChart($('detectors'), `${d.name} · residual ${unitLabel(d.residual_unit)}`, `${d.kind}${hasDelta ? ', band ±δ' : ''}`,
      resSeries, resBands, d.residual_unit, 'residual', h, k);
    ru._mon = D.mon;
    ru._feed = () => (hasDelta ? [run.t, D.rmax, D.rmin, D.dpos, D.dneg] : [run.t, D.rmax, D.rmin]);
    ui.charts.push(ru);
    if (d.threshold_factor != null) {
      const cu = makeChart($('detectors'), `${d.name} · CUSUM ${unitLabel(d.residual_unit)}`, `S1 (up), S2 (down) against λ·δ, λ = ${d.threshold_factor}`, [
        { label: 'S1', stroke: css('--up'), width: lw },
        { label: 'S2', stroke: css('--down'), width: lw },
        { label: 'λ·δ', stroke: css('--text'), dash: [6, 4], width: lw },
      ], [], d.residual_unit, 'CUSUM S', h, k);
      cu._mon = D.mon;
      cu._feed = () => [run.t, D.s1, D.s2, D.thr];
      ui.charts.push(cu);
    }
  });
  buildLanes();
  window.addEventListener('resize', onResize);
  scheduleDraw();
}

function destroyCharts() {
  for (const u of ui.charts) u.destroy();
  ui.charts = [];
  if (ui.lanes) { ui.lanes.destroy(); ui.lanes = null; }
  $('inputs').innerHTML = ''; $('detectors').innerHTML = ''; $('lanes').innerHTML = '';
}

function hatch(ctx, color) {
  const c = document.createElement('canvas');
  c.width = c.height = 10;
  const g = c.getContext('2d');
  g.strokeStyle = color; g.lineWidth = 2.5;
  g.beginPath(); g.moveTo(0, 10); g.lineTo(10, 0); g.moveTo(-5, 5); g.lineTo(5, -5); g.moveTo(5, 15); g.lineTo(15, 5); g.stroke();
  return ctx.createPattern(c, 'repeat');
}

function buildLanes() {
  const run = ui.run;
  const n = run.session.detectors.length;
  const box = $('lanes');
  const rowPx = Math.round(fontPx() * 2.6);
  const opts = {
    width: Math.max(300, box.clientWidth), height: n * rowPx + Math.round(fontPx() * 3.2),
    cursor: { sync: { key: 'hotfire-x', setSeries: false }, drag: { x: true, y: false, setScale: false }, y: false, points: { show: false } },
    select: { show: true },
    legend: { show: false },
    scales: { x: { time: false }, y: { range: [0, n] } },
    axes: [xAxis(), { ...axisCommon(''), size: Math.round(fontPx() * 9.5), gap: 8,
      splits: () => run.session.detectors.map((d, k) => n - k - 0.5),
      values: () => run.session.detectors.map((d) => d.name), grid: { show: false }, ticks: { show: false } }],
    series: [{}, { stroke: 'transparent', points: { show: false } }],
    hooks: { ...syncHooks(), draw: [drawLanes] },
  };
  ui.lanes = new uPlot(opts, [[], []], box);
  // The alarm table beside the lanes takes the width its rows need (style.css), so the lanes'
  // room changes as alarms arrive, not only with the window: they follow their box.
  if (!ui.lanesObserver) {
    let width = box.clientWidth;
    ui.lanesObserver = new ResizeObserver(() => {
      if (!ui.lanes || box.clientWidth === width) return;
      width = box.clientWidth;
      ui.lanes.setSize({ width: Math.max(300, width), height: ui.lanes.height });
    });
    ui.lanesObserver.observe(box);
  }
  attachPanZoom(ui.lanes);
}

function drawLanes(u) {
  const run = ui.run;
  if (!run) return;
  const ctx = u.ctx;
  const { left, top, width, height } = u.bbox;
  const n = run.session.detectors.length;
  const rowH = height / n;
  const off = hatch(ctx, css('--off'));
  const px = (t) => Math.min(left + width, Math.max(left, u.valToPos(t, 'x', true)));
  const pr = devicePixelRatio || 1;
  ctx.save();
  ctx.beginPath(); ctx.rect(left, top, width, height); ctx.clip();
  ctx.font = `${Math.round(fontPx() * 0.75 * pr)}px system-ui, sans-serif`;
  ctx.textBaseline = 'middle';
  for (let k = 0; k < n; k++) {
    const y0 = top + k * rowH + 2 * pr, h = rowH - 4 * pr;
    // Nothing known before the first change: hatched, like any time the detector is not monitoring.
    const iv = intervals(k);
    const firstT = iv.length ? iv[0].start : (run.lastT ?? u.scales.x.max);
    ctx.fillStyle = off; ctx.fillRect(left, y0, px(firstT) - left, h);
    for (const v of iv) {
      const x0 = px(v.start), x1 = Math.max(px(v.end), x0 + 1);
      if (x1 <= left || x0 >= left + width) continue;
      if (v.state !== 'monitoring') {
        ctx.fillStyle = off; ctx.fillRect(x0, y0, x1 - x0, h);
        if (x1 - x0 > 70 * pr) { ctx.fillStyle = css('--text'); ctx.fillText(STATE_LABEL[v.state] || v.state, x0 + 5 * pr, y0 + h / 2); }
        continue;
      }
      ctx.fillStyle = css('--ok'); ctx.fillRect(x0, y0 + h * 0.35, x1 - x0, h * 0.3);
      if (v.flags & FLAG_S1) { ctx.fillStyle = css('--up'); ctx.fillRect(x0, y0, x1 - x0, h / 2); }
      if (v.flags & FLAG_S2) { ctx.fillStyle = css('--down'); ctx.fillRect(x0, y0 + h / 2, x1 - x0, h / 2); }
    }
    // After the newest data: stalled, or the run's end, never blank.
    const status = detectorStatus(k).status;
    if (run.lastT != null && (status === 'stalled' || status === 'ended')) {
      const x0 = px(run.lastT);
      if (x0 < left + width) {
        ctx.fillStyle = off; ctx.fillRect(x0, y0, left + width - x0, h);
        if (left + width - x0 > 90 * pr) { ctx.fillStyle = css('--text'); ctx.fillText(status === 'stalled' ? 'stream stalled' : 'run ended', x0 + 5 * pr, y0 + h / 2); }
      }
    }
  }
  ctx.restore();
}

// On a detector's charts, the spans it was not monitoring are hatched as on its lane.
function shadeNotMonitoring(u, k) {
  const run = ui.run;
  if (!run) return;
  const { left, top, width, height } = u.bbox;
  const ctx = u.ctx;
  ctx.save();
  ctx.globalAlpha = 0.35;
  ctx.fillStyle = hatch(ctx, css('--off'));
  const px = (t) => Math.min(left + width, Math.max(left, u.valToPos(t, 'x', true)));
  for (const v of intervals(k)) {
    if (v.state === 'monitoring') continue;
    const x0 = px(v.start), x1 = px(v.end);
    if (x1 > x0) ctx.fillRect(x0, top, x1 - x0, height);
  }
  ctx.restore();
}

// Wheel: zoom around the cursor; shift+drag: pan. Both leave "follow live".
function attachPanZoom(u) {
  const over = u.over;
  over.addEventListener('wheel', (e) => {
    e.preventDefault();
    const { min, max } = u.scales.x;
    if (min == null) return;
    const at = u.posToVal(e.offsetX, 'x');
    const f = e.deltaY < 0 ? 0.8 : 1.25;
    setFollow(false);
    setX(at - (at - min) * f, at + (max - at) * f);
  }, { passive: false });
  over.addEventListener('mousedown', (e) => {
    if (!e.shiftKey) return;
    e.preventDefault(); e.stopPropagation();
    const x0 = e.clientX, { min, max } = u.scales.x;
    const perPx = (max - min) / u.over.clientWidth;
    setFollow(false);
    const move = (m) => setX(min - (m.clientX - x0) * perPx, max - (m.clientX - x0) * perPx);
    const up = () => { removeEventListener('mousemove', move); removeEventListener('mouseup', up); };
    addEventListener('mousemove', move); addEventListener('mouseup', up);
  }, true);
  over.addEventListener('dblclick', () => { ui.windowS = 0; setFollow(true); });
}

function allPlots() { return ui.lanes ? [...ui.charts, ui.lanes] : ui.charts; }

function setX(min, max) {
  if (!(max > min)) return;
  ui.viewX = { min, max };
  for (const u of allPlots()) u.setScale('x', { min, max });
}

function liveRange() {
  const run = ui.run;
  if (!run || !run.t.length) return null;
  const first = run.t[0], last = run.lastT ?? run.t[run.t.length - 1];
  if (ui.windowS > 0) return { min: Math.max(first, last - ui.windowS), max: Math.max(last, first + 0.1) };
  return { min: first, max: Math.max(last, first + 0.1) };
}

function setFollow(on) {
  ui.follow = on;
  $('follow').classList.toggle('on', on);
  if (on) scheduleDraw();
}

$('follow').addEventListener('click', () => setFollow(!ui.follow));
for (const b of document.querySelectorAll('[data-window]')) {
  b.addEventListener('click', () => { ui.windowS = Number(b.dataset.window); setFollow(true); });
}

function scheduleDraw() {
  if (ui.drawPending) return;
  ui.drawPending = true;
  setTimeout(() => requestAnimationFrame(() => { ui.drawPending = false; draw(); }), 200);
}

function draw() {
  const run = ui.run;
  if (!run) return;
  const range = ui.follow ? liveRange() : ui.viewX;
  for (const u of ui.charts) {
    u.setData(u._feed(), false);
    if (range) u.setScale('x', range);
    // y follows what is in view
    u.setScale('y', yRangeInView(u, range));
  }
  if (ui.lanes) {
    ui.lanes.setData([run.t, run.t.map(() => null)], false);
    if (range) ui.lanes.setScale('x', range); else ui.lanes.redraw();
  }
  renderHeader();
  renderStatus();
}

// The y range of what is in view; on a detector's charts, of the points where it was monitoring
// (start-up and shut-down transients, disarmed, would otherwise flatten the part that matters).
function yRangeInView(u, range) {
  let lo = Infinity, hi = -Infinity;
  const t = u.data[0];
  const mon = u._mon && u._mon.some((m, i) => m && (!range || (t[i] >= range.min && t[i] <= range.max))) ? u._mon : null;
  for (let s = 1; s < u.data.length; s++) {
    const ys = u.data[s];
    for (let i = 0; i < t.length; i++) {
      if (range && (t[i] < range.min || t[i] > range.max)) continue;
      if (mon && !mon[i]) continue;
      const v = ys[i];
      if (v == null) continue;
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
  }
  if (!isFinite(lo)) return { min: -1, max: 1 };
  const pad = (hi - lo) * 0.08 || Math.abs(hi) * 0.05 || 1;
  return { min: lo - pad, max: hi + pad };
}

function onResize() {
  for (const u of ui.charts) u.setSize({ width: chartWidth(u.root.parentNode), height: u.height });
  if (ui.lanes) ui.lanes.setSize({ width: Math.max(300, $('lanes').clientWidth), height: ui.lanes.height });
}

// ---------------------------------------------------------------------------------------------
// Header, status table, alarm list

function renderAll() { renderHeader(); renderStatus(); renderAlarms(); scheduleDraw(); }

function renderHeader() {
  const run = ui.run;
  if (!run) return;
  const s = run.session;
  $('run-id').textContent = s.run_id;
  const badge = $('run-state');
  badge.className = `badge ${s.state}`;
  badge.textContent = s.state === 'open' ? 'live' : s.state;
  const facts = $('run-facts');
  facts.innerHTML = '';
  const fact = (k, v) => { facts.append(`${k} `, el('b', { text: v }), '   '); };
  if (s.bench) fact('bench', s.bench);
  if (s.operator_name) fact('operator', s.operator_name);
  fact('T0', s.t0_utc ? s.t0_utc.replace('T', ' ').replace('Z', ' UTC') : 'not given');
  const through = run.lastT != null ? run.lastT : null;
  fact('data through', through == null ? '–' : `T+${through.toFixed(1)} s`);
  fact('rate', `${s.sample_rate_hz} Hz`);
  fact('open alarms', String([...run.episodes.values()].filter((e) => e.end == null).length));
  if (run.ended && run.ended.code !== 'OK') fact('watch', `ended: ${run.ended.message}`);
  if (run.archived) {
    fact('view', 'from the run archive: hotfired keeps this run there, not live; its alarms and acknowledgements are shown, not its samples');
  } else if (run.closedRecord) {
    fact('view', 'the run was closed before this page followed it: its alarms are shown; per-sample outputs are in its export');
  }
  const last = run.notices[run.notices.length - 1];
  if (last && s.state === 'open') fact('notice', `${last.kind}${last.message ? ': ' + last.message : ''}`);
}

function renderStatus() {
  const run = ui.run;
  if (!run) return;
  const table = $('status');
  table.innerHTML = '';
  run.session.detectors.forEach((d, k) => {
    const st = detectorStatus(k);
    table.append(el('tr', { 'data-detector': d.name, 'data-status': st.status },
      el('td', { class: 'name', text: d.name }), el('td', { class: 'st', text: st.text })));
  });
}

function renderAlarms() {
  const run = ui.run;
  if (!run) return;
  const body = $('alarms').querySelector('tbody');
  body.innerHTML = '';
  const eps = [...run.episodes.values()].sort((a, b) => b.id - a.id);
  $('no-alarms').hidden = eps.length > 0;
  $('alarm-count').textContent = eps.length ? `${eps.length} episode${eps.length === 1 ? '' : 's'}` : '';
  for (const ep of eps) {
    const tr = el('tr', { 'data-episode': String(ep.id), class: ep.end == null ? 'open' : 'cleared' });
    const arrow = ep.direction === 's1' ? '▲' : '▼';
    tr.append(el('td', { text: String(ep.id) }), el('td', { text: ep.detector_name }),
      el('td', { class: ep.direction, text: `${arrow} ${ep.flag}` }),
      el('td', { text: fmtS(ep.start), title: utcAt(ep.start) }),
      el('td', { text: ep.end == null ? 'open' : fmtS(ep.end), title: ep.end == null ? '' : utcAt(ep.end) }));
    const ack = el('td', { class: 'ack' });
    if (ep.acks.length) {
      ack.append(ep.acks.map((a) => `✔ ${a.by}${a.note ? ` (${a.note})` : ''}`).join('; '));
    } else if (run.archived) {
      ack.append(el('span', { class: 'quiet', text: 'not acknowledged', title: 'an archived run is a record: it takes no acknowledgement' }));
    } else {
      const b = el('button', { type: 'button', text: 'Acknowledge', 'data-ack': String(ep.id) });
      b.addEventListener('click', () => openAck(ep));
      ack.append(b);
    }
    tr.append(ack);
    body.append(tr);
  }
}

let ackEpisode = null;
function openAck(ep) {
  ackEpisode = ep;
  $('ack-what').textContent = `#${ep.id} · ${ep.detector_name} · ${ep.flag} at ${fmtS(ep.start)}`;
  $('ack-error').textContent = '';
  $('ack-by').value = localStorage.getItem('hotfire.ack_by') || '';
  $('ack-note').value = '';
  $('ack-dialog').showModal();
  ($('ack-by').value ? $('ack-note') : $('ack-by')).focus();
}
$('ack-cancel').addEventListener('click', () => $('ack-dialog').close());
$('ack-form').addEventListener('submit', async (ev) => {
  ev.preventDefault();
  const by = $('ack-by').value.trim();
  if (!by) { $('ack-error').textContent = 'Your name is required.'; return; }
  localStorage.setItem('hotfire.ack_by', by);
  try {
    await api('/api/acknowledge', { body: { backend: ui.selected.backend, session_id: ui.selected.session_id,
      event_id: ackEpisode.id, by, note: $('ack-note').value } });
    $('ack-dialog').close();
  } catch (e) {
    $('ack-error').textContent = e.message;
  }
});

// ---------------------------------------------------------------------------------------------
// Appearance and start

function applyLook() {
  const theme = localStorage.getItem('hotfire.theme') || 'theme-dark';
  const size = localStorage.getItem('hotfire.size') || 'size-laptop';
  document.body.className = `${theme} ${size}`;
  $('theme').value = theme; $('size').value = size;
  if (ui.run) buildCharts();
}
$('theme').addEventListener('change', () => { localStorage.setItem('hotfire.theme', $('theme').value); applyLook(); });
$('size').addEventListener('change', () => { localStorage.setItem('hotfire.size', $('size').value); applyLook(); });

setInterval(refreshSessions, 3000);
setInterval(() => { if (ui.run) { renderStatus(); if (ui.lanes) ui.lanes.redraw(); } }, 1000);

// For the browser test and the curious: what the page shows, as data.
window.hotfireDashboard = {
  run: () => ui.run,
  flagIntervals: (name) => {
    const k = ui.run ? ui.run.session.detectors.findIndex((d) => d.name === name) : -1;
    return k < 0 ? [] : intervals(k).filter((v) => v.state === 'monitoring' && (v.flags & (FLAG_S1 | FLAG_S2)));
  },
  status: (name) => {
    const k = ui.run ? ui.run.session.detectors.findIndex((d) => d.name === name) : -1;
    return k < 0 ? null : detectorStatus(k);
  },
};

applyLook();
api('/api/me').then(showApp, () => showLogin(''));
