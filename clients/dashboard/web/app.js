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
  alarmsPending: false,
  expanded: new Set(), // alarm groups shown open, by their first alarm's id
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
  document.title = 'Hotfire — live runs';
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
  ui.expanded.clear();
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
  scheduleAlarms();
}

// A watch opened mid-run delivers the run's alarm history in one burst: the table and header are
// rebuilt once per frame, not once per event.
function scheduleAlarms() {
  if (ui.alarmsPending) return;
  ui.alarmsPending = true;
  requestAnimationFrame(() => { ui.alarmsPending = false; renderAlarms(); renderHeader(); });
}

// ---------------------------------------------------------------------------------------------
// What a detector is doing now: never a blank that reads as "all clear".

// What a flag means to the people reading it: the configuration's s1_meaning/s2_meaning ("leak
// or blockage upstream"), else the flag's name; `raw` is the name (flow_coefficient_low), which
// the page keeps at hand in small text and tooltips.
function flagMeaning(k, direction) {
  const info = ui.run && ui.run.session.detectors[k];
  if (!info) return { meaning: '', raw: '' };
  const raw = direction === 's1' ? info.s1_flag : info.s2_flag;
  const meaning = direction === 's1' ? info.s1_meaning : info.s2_meaning;
  return { meaning: meaning || raw || direction.toUpperCase(), raw: raw || '' };
}
function changeOnly(k) { const info = ui.run.session.detectors[k]; return !!info && info.evidence === 'change'; }

// A meaning with its raw flag name: the meaning first, the name in small text and the tooltip.
function meaningNode(k, direction, rawFallback) {
  const { meaning, raw } = flagMeaning(k, direction);
  const name = raw || rawFallback || '';
  const arrow = direction === 's1' ? '▲' : '▼';
  const span = el('span', { class: `meaning ${direction}`, title: name ? `flag ${name}` : '', 'data-flag': name },
    `${arrow} ${meaning}`);
  if (name && name !== meaning) span.append(' ', el('small', { class: 'raw', text: name }));
  return span;
}

// The detector's condition from its newest data, whatever the stream does now:
//   kind 'fault'   a detector that holds faults as states has a flag up (or an episode still open);
//   kind 'change'  a detector that sees changes, not states, has a flag up (or an episode open);
//   kind 'caution' such a detector flagged earlier and is quiet now: a fault may persist unseen;
//   kind 'ok'      monitoring, nothing flagged; kind 'off': not monitoring, or no data yet.
function detectorCondition(k) {
  const run = ui.run;
  const list = run.changes[k] || [];
  const last = list[list.length - 1];
  if (!last) return { kind: 'off', text: 'NO DATA YET — not monitoring' };
  if (last.state !== 'monitoring') return { kind: 'off', text: `NOT MONITORING — ${STATE_LABEL[last.state] || last.state}` };
  // A detector whose references learn what it flags sees changes (edges), not states: its flag
  // means "a change was detected", and its silence afterwards is not "no fault".
  const change = changeOnly(k);
  const kind = change ? 'change' : 'fault';
  const what = change ? 'CHANGE DETECTED' : 'FAULT PRESENT';
  // Both flags can be up at once (a coefficient stuck low while it reads high): both are said.
  const up = [[FLAG_S1, 's1'], [FLAG_S2, 's2']].filter(([bit]) => last.flags & bit).map(([, dir]) => ({ dir, ...flagMeaning(k, dir) }));
  if (up.length) {
    return { kind, text: `${what} ${up.map((m) => `${m.dir === 's1' ? '▲' : '▼'} ${m.meaning}`).join(' and ')}`,
      meaning: up.map((m) => m.meaning).join(' and '), raw: up.map((m) => m.raw).join(', '), since: last.t };
  }
  // The flag can drop inside an episode's merge gap: the episode is still open, so say so.
  const eps = [...run.episodes.values()].filter((e) => e.detector === k);
  const openEpisode = eps.find((e) => e.end == null);
  if (openEpisode) {
    const m = flagMeaning(k, openEpisode.direction);
    return { kind, text: `ALARM OPEN — ${m.meaning} since ${openEpisode.start.toFixed(2)} s (flag down now)`,
      meaning: m.meaning, raw: m.raw, since: openEpisode.start };
  }
  if (change) {
    const lastEpisode = eps.sort((a, b) => a.start - b.start).pop();
    if (lastEpisode) {
      const m = flagMeaning(k, lastEpisode.direction);
      return { kind: 'caution', text: `CHANGE SEEN at ${lastEpisode.start.toFixed(2)} s (${m.meaning}) — sees changes, not states: a fault may persist`,
        meaning: m.meaning, raw: m.raw, since: lastEpisode.start };
    }
    return { kind: 'ok', text: 'monitoring — no change seen (this detector sees changes, not states)' };
  }
  return { kind: 'ok', text: 'monitoring — nominal' };
}

const STATUS_OF_KIND = { fault: 'alarm', change: 'alarm', caution: 'caution', ok: 'ok', off: 'off' };

function stalledFor() {
  const run = ui.run;
  return run.session.state === 'open' && Date.now() - run.lastDataWall > STALL_MS ? Date.now() - run.lastDataWall : 0;
}

function detectorStatus(k) {
  const run = ui.run;
  // A run's record (closed, archived) has no samples: it has ended, not "no data yet".
  if (run.session.state !== 'open') return { status: 'ended', text: `RUN ${run.session.state.toUpperCase()} — not monitoring` };
  const cond = detectorCondition(k);
  const stalled = stalledFor();
  if (stalled && (run.changes[k] || []).length) {
    return { status: 'stalled', condition: cond.kind,
      text: `STREAM STALLED — no data for ${Math.round(stalled / 1000)} s; last known: ${cond.text}` };
  }
  return { status: STATUS_OF_KIND[cond.kind], condition: cond.kind, text: cond.text };
}

// The run in one line, worst first: what is wrong now, not only that something flagged.
function runVerdict() {
  const run = ui.run;
  const s = run.session;
  const eps = [...run.episodes.values()];
  if (s.state !== 'open') {
    const open = eps.filter((e) => e.end == null).length;
    return { kind: 'ended', head: `RUN ${s.state.toUpperCase()}`,
      text: `not monitoring; ${eps.length} alarm${eps.length === 1 ? '' : 's'} in its record${open ? `, ${open} open at its end` : ''}` };
  }
  const conds = s.detectors.map((d, k) => ({ ...detectorCondition(k), name: d.name }));
  const list = (cs) => cs.map((c) => `${c.meaning} (${c.name})`).join(' · ');
  const faults = conds.filter((c) => c.kind === 'fault');
  const changes = conds.filter((c) => c.kind === 'change');
  const cautions = conds.filter((c) => c.kind === 'caution');
  const monitoring = conds.filter((c) => c.kind !== 'off').length;
  let v;
  if (faults.length) {
    v = { kind: 'fault', head: 'FAULT PRESENT', text: list(faults) + (changes.length ? ` · change also detected: ${list(changes)}` : '') };
  } else if (changes.length) {
    v = { kind: 'change', head: 'CHANGE DETECTED', text: `${list(changes)} — these detectors see changes, not states: they cannot say whether a fault persists` };
  } else if (cautions.length) {
    v = { kind: 'caution', head: 'NO FLAG UP — BUT NOT CLEAR',
      text: `${cautions.map((c) => `${c.name} saw a change at ${c.since.toFixed(2)} s (${c.meaning})`).join(' · ')}; it sees changes, not states: a fault may persist` };
  } else if (monitoring) {
    const off = conds.filter((c) => c.kind === 'off');
    v = { kind: 'nominal', head: 'MONITORING, NOMINAL',
      text: off.length ? `${monitoring} of ${conds.length} detectors monitoring; not monitoring: ${off.map((c) => c.name).join(', ')}` : 'no detector flags' };
  } else {
    const states = [...new Set(conds.map((c) => c.text.replace(/^NOT MONITORING — /, '').replace(/ — not monitoring$/, '')))];
    v = { kind: 'off', head: 'NOT MONITORING', text: states.join(', ') };
  }
  const stalled = stalledFor();
  if (stalled && run.lastT != null) {
    v.stalled = true;
    v.head = `STREAM STALLED (no data for ${Math.round(stalled / 1000)} s) — last known at T+${run.lastT.toFixed(1)} s: ${v.head}`;
  }
  return v;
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
  u._title = title;
  attachPanZoom(u);
  return u;
}

// The limits of the run's redlines on `channel` ([{detector, side, value}]), in the channel's
// unit or (`si`) in SI, from the session's detectors (watch_json.h: "limits").
function redlineLimits(s, channel, si) {
  const out = [];
  for (const d of s.detectors) {
    if (!d.limits || d.limits.channel !== channel) continue;
    for (const side of ['low', 'high']) {
      const v = d.limits[si ? `${side}_si` : side];
      if (v != null) out.push({ detector: d.name, side, value: v });
    }
  }
  return out;
}
function limitSeries(l, lw) {
  return { label: `${l.detector} ${l.side} limit`, stroke: css(l.side === 'high' ? '--up' : '--down'), dash: [10, 5], width: lw + 0.4,
    points: { show: false } };
}
// The limits a chart draws, on its box for people and tests: data-limits="p_out_redline low 3360000; ...".
function markLimits(u, limits) {
  u._limits = limits;
  if (limits.length) u.root.parentNode.dataset.limits = limits.map((l) => `${l.detector} ${l.side} ${l.value}`).join('; ');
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
    // The redlines on these channels, as configured (the channel's unit, as the chart).
    const limits = idx.flatMap((c) => redlineLimits(s, s.channels[c].name, false));
    for (const l of limits) series.push(limitSeries(l, lw));
    const u = makeChart($('inputs'), s.channels.filter((c, i) => idx.includes(i)).map((c) => c.name).join(', '),
      'min/max per point, as the bench sent them', series, bands, unit, 'value', h);
    u._feed = () => [run.t, ...idx.flatMap((c) => [run.inputs[c].max, run.inputs[c].min]), ...limits.map((l) => run.t.map(() => l.value))];
    // With a redline, y follows the spans it was armed, as its own chart does: start-up from 0
    // would otherwise press the signal and its limits into one line.
    const redline = limits.length ? s.detectors.findIndex((d) => d.name === limits[0].detector) : -1;
    if (redline >= 0) u._mon = run.det[redline].mon;
    markLimits(u, limits);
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
    // A redline's residual is its channel's value in SI: its limits in SI beside it.
    const limits = d.limits ? redlineLimits(s, d.limits.channel, true).filter((l) => l.detector === d.name) : [];
    for (const l of limits) resSeries.push(limitSeries(l, lw));
    const ru = makeChart($('detectors'), `${d.name} · ${d.limits ? 'value' : 'residual'} ${unitLabel(d.residual_unit)}`,
      `${d.kind}${hasDelta ? ', band ±δ' : ''}${limits.length ? ', with its limits' : ''}`,
      resSeries, resBands, d.residual_unit, d.limits ? 'value' : 'residual', h, k);
    ru._mon = D.mon;
    const base = () => (hasDelta ? [run.t, D.rmax, D.rmin, D.dpos, D.dneg] : [run.t, D.rmax, D.rmin]);
    ru._feed = () => [...base(), ...limits.map((l) => run.t.map(() => l.value))];
    markLimits(ru, limits);
    ui.charts.push(ru);
    if (d.threshold_factor != null) {
      const cu = makeChart($('detectors'), `${d.name} · CUSUM ${unitLabel(d.residual_unit)}`, `S1 ▲ ${flagMeaning(k, 's1').meaning}, S2 ▼ ${flagMeaning(k, 's2').meaning}; against λ·δ, λ = ${d.threshold_factor}`, [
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
  ctx.textAlign = 'left';  // uPlot leaves the y axis's alignment (right) on the context
  const labels = [];
  for (let k = 0; k < n; k++) {
    const y0 = top + k * rowH + 2 * pr, h = rowH - 4 * pr;
    // Nothing known before the first change: hatched, like any time the detector is not monitoring.
    const iv = intervals(k);
    const firstFlag = changeOnly(k) ? iv.find((v) => v.state === 'monitoring' && (v.flags & (FLAG_S1 | FLAG_S2))) : null;
    const cautionFrom = firstFlag ? firstFlag.start : null;
    const firstT = iv.length ? iv[0].start : (run.lastT ?? u.scales.x.max);
    ctx.fillStyle = off; ctx.fillRect(left, y0, px(firstT) - left, h);
    for (const v of iv) {
      const x0 = px(v.start), x1 = Math.max(px(v.end), x0 + 1);
      if (x1 <= left || x0 >= left + width) continue;
      if (v.state !== 'monitoring') {
        ctx.fillStyle = off; ctx.fillRect(x0, y0, x1 - x0, h);
        labels.push({ text: STATE_LABEL[v.state] || v.state, x0, x1, y: y0 + h / 2, lane: k });
        continue;
      }
      // Quiet after a change it saw, a detector that sees changes, not states, is not "no fault".
      ctx.fillStyle = css(cautionFrom != null && v.start >= cautionFrom ? '--caution' : '--ok');
      ctx.fillRect(x0, y0 + h * 0.35, x1 - x0, h * 0.3);
      if (v.flags & FLAG_S1) { ctx.fillStyle = css('--up'); ctx.fillRect(x0, y0, x1 - x0, h / 2); }
      if (v.flags & FLAG_S2) { ctx.fillStyle = css('--down'); ctx.fillRect(x0, y0 + h / 2, x1 - x0, h / 2); }
    }
    // After the newest data: stalled, or the run's end, never blank.
    const status = detectorStatus(k).status;
    if (run.lastT != null && (status === 'stalled' || status === 'ended')) {
      const x0 = px(run.lastT);
      if (x0 < left + width) {
        ctx.fillStyle = off; ctx.fillRect(x0, y0, left + width - x0, h);
        labels.push({ text: status === 'stalled' ? 'stream stalled' : 'run ended', x0, x1: left + width, y: y0 + h / 2, lane: k });
      }
    }
  }
  // The names of the hatched spans, after every span is filled (a later span cannot paint over
  // half a name), each only where it fits whole: the status table says it in words anyway.
  u._labels = [];
  const pad = 4 * pr;
  for (const l of labels) {
    const w = ctx.measureText(l.text).width;
    if (l.x1 - l.x0 < w + 2 * pad) continue;
    const plate = ctx.measureText('M').width * 1.3;
    ctx.fillStyle = css('--panel');
    ctx.fillRect(l.x0 + pad / 2, l.y - plate / 2, w + pad, plate);
    ctx.fillStyle = css('--text');
    ctx.fillText(l.text, l.x0 + pad, l.y);
    u._labels.push({ text: l.text, lane: l.lane, left: (l.x0 + pad) / pr, right: (l.x0 + pad + w) / pr, spanLeft: l.x0 / pr, spanRight: l.x1 / pr });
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
  renderCounts();
  renderVerdict();
  const facts = $('run-facts');
  facts.innerHTML = '';
  const fact = (k, v) => { facts.append(el('span', { class: 'fact' }, `${k} `, el('b', { text: v }))); };
  if (s.bench) fact('bench', s.bench);
  if (s.operator_name) fact('operator', s.operator_name);
  fact('T0', s.t0_utc ? s.t0_utc.replace('T', ' ').replace('Z', ' UTC') : 'not given');
  const through = run.lastT != null ? run.lastT : null;
  fact('data through', through == null ? '–' : `T+${through.toFixed(1)} s`);
  fact('rate', `${s.sample_rate_hz} Hz`);
  if (run.ended && run.ended.code !== 'OK') fact('watch', `ended: ${run.ended.message}`);
  if (run.archived) {
    fact('view', 'from the run archive: hotfired keeps this run there, not live; its alarms and acknowledgements are shown, not its samples');
  } else if (run.closedRecord) {
    fact('view', 'the run was closed before this page followed it: its alarms are shown; per-sample outputs are in its export');
  }
  const last = run.notices[run.notices.length - 1];
  if (last && s.state === 'open') fact('notice', `${last.kind}${last.message ? ': ' + last.message : ''}`);
}

// Two numbers an operator reads at once: how many alarms are active now (their episode is still
// open: the flag is up, or dropped less than the merge gap ago) and how many nobody has
// acknowledged yet (active or not).
function alarmCounts() {
  const eps = [...ui.run.episodes.values()];
  return { active: eps.filter((e) => e.end == null).length, unacked: eps.filter((e) => !e.acks.length).length, total: eps.length };
}

function renderCounts() {
  const { active, unacked } = alarmCounts();
  // The tab says it too, for a page behind others.
  document.title = `${active ? `⚠ ${active} active · ` : ''}${unacked ? `${unacked} unacknowledged · ` : ''}${ui.run.session.run_id} — Hotfire`;
  const a = $('count-active'), u = $('count-unacked');
  a.dataset.count = String(active);
  a.className = `count-badge ${active ? 'hot' : 'calm'}`;
  a.textContent = active ? `${active} alarm${active === 1 ? '' : 's'} active` : 'no alarm active';
  a.title = 'alarm episodes still open: the flag is up (or dropped less than the merge gap ago)';
  u.dataset.count = String(unacked);
  u.className = `count-badge ${unacked ? 'warn' : 'calm'}`;
  u.textContent = unacked ? `${unacked} unacknowledged` : 'all acknowledged';
  u.title = 'alarm episodes of this run nobody has acknowledged yet, active or not';
}

function renderVerdict() {
  const v = runVerdict();
  const box = $('verdict');
  box.dataset.verdict = v.kind;
  box.dataset.stalled = String(!!v.stalled);
  box.innerHTML = '';
  box.append(el('b', { text: v.head || '' }), v.text ? ` — ${v.text}` : '');
}

function renderStatus() {
  const run = ui.run;
  if (!run) return;
  const table = $('status');
  table.innerHTML = '';
  run.session.detectors.forEach((d, k) => {
    const st = detectorStatus(k);
    table.append(el('tr', { 'data-detector': d.name, 'data-status': st.status, 'data-condition': st.condition || '' },
      el('td', { class: 'name', text: d.name, title: `${d.kind}; its flags are evidence of ${d.evidence === 'change' ? 'changes (it learns what it flags)' : 'a fault state (they last as long as the fault)'}` }),
      el('td', { class: 'st', text: st.text })));
  });
  if (ui.run) renderVerdict();
}

// ---------------------------------------------------------------------------------------------
// Alarm groups: one physical event raises several detectors at once (a blockage: the flow
// coefficient, the outlet pressure's CUSUM, two redlines and the group detector within half a
// second). The page shows them as one row, expandable to the alarms.
//
// Rule (docs/dashboard.md): alarms in order of start; an alarm joins an earlier group when it
// started at most GROUP_WINDOW_S after the group's first alarm, its detector has no alarm in the
// group yet, and it overlaps in time an alarm of the group (started before that one ended, or
// while it is still open). Otherwise it begins a group of its own. A group of one is shown as a
// plain alarm row. Groups are recomputed from the episodes at every alarm event; a group is
// named by its first alarm's id, so an expanded group stays expanded as alarms join it.

const GROUP_WINDOW_S = 1.0;

function groupAlarms(episodes) {
  const eps = [...episodes].sort((a, b) => a.start - b.start || a.id - b.id);
  const groups = [];
  for (const ep of eps) {
    // Only the groups begun within the window can take it (groups are in order of start); of
    // those, the earliest that does.
    let g = null;
    for (let i = groups.length - 1; i >= 0 && ep.start - groups[i].start <= GROUP_WINDOW_S; i--) {
      const c = groups[i];
      if (!c.members.some((m) => m.detector === ep.detector) && c.members.some((m) => m.end == null || ep.start <= m.end)) g = c;
    }
    if (g) g.members.push(ep); else groups.push({ id: ep.id, start: ep.start, members: [ep] });
  }
  return groups;
}

// Start over end, one cell: the table stays narrow enough to sit beside the lanes.
function timeCell(start, endText, endTitle) {
  return el('td', { class: 'time' }, el('div', { class: 'start', text: fmtS(start), title: utcAt(start) }),
    el('div', { class: `end${/active/.test(endText) ? ' active' : ''}`, text: `→ ${endText}`, title: endTitle }));
}

function episodeRow(ep, inGroup) {
  const run = ui.run;
  const tr = el('tr', { 'data-episode': String(ep.id), class: `${ep.end == null ? 'open' : 'cleared'}${inGroup != null ? ' member' : ''}` });
  if (inGroup != null) tr.dataset.memberOf = String(inGroup);
  const change = changeOnly(ep.detector);
  tr.append(el('td', { class: 'id', text: inGroup != null ? `└ ${ep.id}` : String(ep.id) }),
    el('td', { class: 'what' }, el('div', { class: 'det', text: ep.detector_name }), meaningNode(ep.detector, ep.direction, ep.flag)),
    timeCell(ep.start, ep.end == null ? 'active' : fmtS(ep.end),
      ep.end == null ? 'the episode is still open' : `${utcAt(ep.end)}${change ? ' — flag down; this detector sees changes, not states: the fault may persist' : ''}`));
  const ack = el('td', { class: 'ack' });
  if (ep.acks.length) {
    ack.append(el('span', { class: 'acked', text: ep.acks.map((a) => `✔ ${a.by}${a.note ? ` (${a.note})` : ''}`).join('; ') }));
  } else if (run.archived) {
    ack.append(el('span', { class: 'quiet', text: 'not acknowledged', title: 'an archived run is a record: it takes no acknowledgement' }));
  } else {
    const b = el('button', { type: 'button', text: 'Acknowledge', 'data-ack': String(ep.id) });
    b.addEventListener('click', () => openAck([ep]));
    ack.append(b);
  }
  tr.append(ack);
  return tr;
}

function groupRow(g) {
  const run = ui.run;
  const expanded = ui.expanded.has(g.id);
  const members = [...g.members].sort((a, b) => a.id - b.id);
  const unacked = members.filter((e) => !e.acks.length);
  const active = members.filter((e) => e.end == null);
  const tr = el('tr', { class: `group ${active.length ? 'open' : 'cleared'}`, 'data-group': String(g.id),
    'data-members': members.map((e) => e.id).join(','), 'aria-expanded': String(expanded) });
  const toggle = el('button', { type: 'button', class: 'expand', 'data-expand': String(g.id),
    title: expanded ? 'hide the alarms of this event' : 'show the alarms of this event', text: `${expanded ? '▾' : '▸'} ${members.length}` });
  toggle.addEventListener('click', () => {
    if (ui.expanded.has(g.id)) ui.expanded.delete(g.id); else ui.expanded.add(g.id);
    renderAlarms();
  });
  const dets = [...new Set(members.map((e) => e.detector_name))];
  const what = el('td', { class: 'what' }, el('div', { class: 'event', text: `one event, ${dets.length} detectors` }));
  const list = el('ul', { class: 'event-list' });
  for (const e of members) list.append(el('li', {}, el('span', { class: 'det', text: e.detector_name }), ' ', meaningNode(e.detector, e.direction, e.flag)));
  what.append(list);
  const ends = members.map((e) => e.end);
  tr.append(el('td', { class: 'id' }, toggle),
    what,
    timeCell(g.start, active.length ? `${active.length} active` : fmtS(Math.max(...ends)), active.length ? 'alarms of this event still open' : utcAt(Math.max(...ends))));
  const ack = el('td', { class: 'ack' });
  if (!unacked.length) {
    ack.append(el('span', { class: 'acked', text: `✔ all ${members.length} acknowledged` }));
  } else if (run.archived) {
    ack.append(el('span', { class: 'quiet', text: `${unacked.length} of ${members.length} not acknowledged` }));
  } else {
    if (unacked.length < members.length) ack.append(el('span', { class: 'quiet', text: `${members.length - unacked.length} of ${members.length} acknowledged ` }));
    const b = el('button', { type: 'button', text: `Acknowledge ${unacked.length}`, 'data-ack-group': String(g.id),
      title: 'acknowledges each unacknowledged alarm of this event, one record per alarm' });
    b.addEventListener('click', () => openAck(unacked));
    ack.append(b);
  }
  tr.append(ack);
  return tr;
}

function renderAlarms() {
  const run = ui.run;
  if (!run) return;
  const body = $('alarms').querySelector('tbody');
  body.innerHTML = '';
  const groups = groupAlarms(run.episodes.values()).sort((a, b) => b.start - a.start || b.id - a.id);
  const n = run.episodes.size;
  $('no-alarms').hidden = n > 0;
  const multi = groups.filter((g) => g.members.length > 1).length;
  $('alarm-count').textContent = n ? `${n} episode${n === 1 ? '' : 's'}${multi ? `, ${groups.length} event${groups.length === 1 ? '' : 's'}` : ''}` : '';
  for (const g of groups) {
    if (g.members.length === 1) { body.append(episodeRow(g.members[0], null)); continue; }
    body.append(groupRow(g));
    for (const ep of [...g.members].sort((a, b) => a.id - b.id)) {
      const tr = episodeRow(ep, g.id);
      tr.hidden = !ui.expanded.has(g.id);
      body.append(tr);
    }
  }
}

// The acknowledgement dialog, for one alarm or the unacknowledged alarms of one event: each is
// acknowledged through hotfired's AcknowledgeAlarm, one record per alarm, with the same name
// and note.
let ackEpisodes = [];
function openAck(eps) {
  ackEpisodes = eps;
  const what = $('ack-what');
  what.innerHTML = '';
  if (eps.length === 1) {
    const ep = eps[0];
    what.append(`#${ep.id} · ${ep.detector_name} · `, meaningNode(ep.detector, ep.direction, ep.flag), ` at ${fmtS(ep.start)}`);
  } else {
    what.append(`${eps.length} alarms of one event at ${fmtS(Math.min(...eps.map((e) => e.start)))}`);
    const ul = el('ul', { class: 'ack-list' });
    for (const ep of eps) ul.append(el('li', {}, `#${ep.id} ${ep.detector_name}: `, meaningNode(ep.detector, ep.direction, ep.flag)));
    what.append(ul);
  }
  $('ack-submit').textContent = eps.length === 1 ? 'Acknowledge' : `Acknowledge ${eps.length} alarms`;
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
  const note = $('ack-note').value;
  const failed = [];
  $('ack-submit').disabled = true;
  // One after the other: each is its own record in hotfired; a refusal (a viewer's token) names
  // the alarms it concerns and stops there, the ones already acknowledged stay so.
  for (const ep of ackEpisodes) {
    if (ep.acks.length) continue;
    try {
      await api('/api/acknowledge', { body: { backend: ui.selected.backend, session_id: ui.selected.session_id, event_id: ep.id, by, note } });
    } catch (e) {
      failed.push(`#${ep.id}: ${e.message}`);
      if (e.status === 403 || e.status === 401) break;
    }
  }
  $('ack-submit').disabled = false;
  if (failed.length) $('ack-error').textContent = failed.join('; '); else $('ack-dialog').close();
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
  // Each chart's title and the limit lines it draws ([{detector, side, value}]), with the values
  // of those series as plotted (every point of a limit line is its limit).
  charts: () => ui.charts.map((u) => ({ title: u._title,
    series: u.series.slice(1).map((x) => x.label),
    limits: (u._limits || []).map((l) => ({ ...l, plotted: [...new Set(u.data[u.series.findIndex((x) => x.label === `${l.detector} ${l.side} limit`)] || [])] })) })),
  // The state names written on the lanes, with the span each names (CSS px in the lanes' canvas).
  laneLabels: () => (ui.lanes && ui.lanes._labels) || [],
  groups: () => (ui.run ? groupAlarms(ui.run.episodes.values()).map((g) => g.members.map((e) => e.id)) : []),
  counts: () => (ui.run ? alarmCounts() : null),
  verdict: () => (ui.run ? runVerdict() : null),
  status: (name) => {
    const k = ui.run ? ui.run.session.detectors.findIndex((d) => d.name === name) : -1;
    return k < 0 ? null : detectorStatus(k);
  },
};

applyLook();
api('/api/me').then(showApp, () => showLogin(''));
