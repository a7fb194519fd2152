// Kite winch operator console: one WebSocket to the console node, uPlot charts, commands.
// No build step; everything this page needs is served by the console node itself.
'use strict';
(function () {
  const WINDOW_S = 60;            // seconds of history in each chart
  const STALE_S = 1.0;            // a value older than this is shown grey
  const DEG = 180 / Math.PI;
  const COLORS = ['#000000', '#0040c0', '#b00000', '#007a00'];
  const $ = (id) => document.getElementById(id);
  const K = window.kiteConsole = { frames: 0, lastFrame: null, hello: null, results: [], connected: false };

  // ---- connection -------------------------------------------------------------------------
  // a network console's token is an HttpOnly cookie by now (the server moved it out of the URL): the
  // WebSocket handshake carries it like any other request of this page
  let ws = null, nextId = 1;
  const pending = {};
  function connect() {
    const url = (location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws';
    ws = new WebSocket(url);
    ws.onopen = () => { K.connected = true; setConn(true); };
    ws.onclose = () => { K.connected = false; setConn(false); setTimeout(connect, 1000); };
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch (e) { return; }
      if (m.type === 'frame') onFrame(m);
      else if (m.type === 'hello') onHello(m);
      else if (m.type === 'result') onResult(m);
    };
  }
  function setConn(ok) {
    const c = $('conn');
    c.className = ok ? 'ok' : 'bad';
    c.textContent = ok ? 'connected to console node' : 'NO CONNECTION to console node — reconnecting';
    updateBanner();
  }
  function send(obj, onDone) {
    if (!ws || ws.readyState !== 1) { if (onDone) onDone({ accepted: false, message: 'not connected to the console node' }); return false; }
    obj.id = nextId++;
    if (onDone) pending[obj.id] = onDone;
    ws.send(JSON.stringify(obj));
    return true;
  }
  function onResult(m) {
    K.results.push(m);
    const cb = pending[m.id];
    delete pending[m.id];
    if (cb) cb(m); else showReason(m.accepted, (m.cmd || 'command') + ': ' + m.message);
  }

  // ---- flags: replay and command availability ---------------------------------------------
  let flags = { replay: false, commands_enabled: true, estop_enabled: true };
  function applyFlags(f) {
    flags = { replay: !!f.replay, commands_enabled: !!f.commands_enabled, estop_enabled: !!f.estop_enabled };
    document.body.classList.toggle('replay', flags.replay);
    document.querySelectorAll('.cmd').forEach((b) => { b.disabled = !flags.commands_enabled; });
    document.querySelectorAll('#setpoints input').forEach((i) => { i.disabled = !flags.commands_enabled; });
    $('estop').disabled = !flags.estop_enabled;
    updateBanner();
  }
  function updateBanner() {
    const b = $('banner');
    let text = '', bad = false;
    if (!K.connected) { text = 'NO CONNECTION to the console node'; bad = true; }
    else if (flags.replay) text = 'REPLAY — showing a recorded bag; commands are disabled';
    b.hidden = !text; b.textContent = text; b.className = bad ? 'bad' : '';
    document.body.classList.toggle('has-banner', !!text);
  }

  // ---- E-STOP and modes -------------------------------------------------------------------
  function estop() {
    const b = $('estop');
    if (b.disabled) return;
    b.classList.add('pressed');
    K.estopAt = performance.now(); K.estopWall = Date.now();
    showReason(null, 'E-STOP sent…');
    const ok = send({ cmd: 'estop' }, (m) => {
      b.classList.remove('pressed');
      showReason(m.accepted, 'E-STOP: ' + m.message);
    });
    if (!ok) { b.classList.remove('pressed'); showReason(false, 'E-STOP NOT SENT: no connection to the console node'); }
  }
  $('estop').addEventListener('click', estop);
  // Space and Escape stop from anywhere: capture phase, so no focused button or field eats them
  document.addEventListener('keydown', (e) => {
    if (e.key === 'Escape' || e.code === 'Space' || e.key === ' ') {
      e.preventDefault(); e.stopPropagation();
      if (!e.repeat) estop();
    }
  }, true);
  // a focused button "clicks" on Space's release: swallow it
  document.addEventListener('keyup', (e) => {
    if (e.code === 'Space' || e.key === ' ') { e.preventDefault(); e.stopPropagation(); }
  }, true);

  function showReason(accepted, text) {
    const r = $('reason');
    r.textContent = text;
    r.className = accepted === true ? 'accepted' : accepted === false ? 'refused' : '';
  }
  // Release, LAUNCH, re-arm and leaving STOP are confirmed by the server (console/confirm.py): the first
  // press is answered with a nonce and a prompt and arms the button; a second press before the nonce
  // expires sends it back. Only one button is armed at a time.
  const armed = new Map();   // button -> { nonce, timer, text }
  function disarm(btn) {
    const a = armed.get(btn);
    if (!a) return;
    clearTimeout(a.timer); armed.delete(btn);
    btn.classList.remove('confirm'); btn.textContent = a.text;
  }
  function sendConfirmed(btn, obj, label, armedText, onDone) {
    const a = armed.get(btn);
    if (a) obj.nonce = a.nonce;
    Array.from(armed.keys()).forEach(disarm);
    btn.classList.add('pending');
    send(obj, (m) => {
      btn.classList.remove('pending');
      if (!m.accepted && m.confirm) {
        const text = btn.textContent, ttl = m.confirm.ttl_s;
        btn.classList.add('confirm'); if (armedText) btn.textContent = armedText;
        armed.set(btn, { nonce: m.confirm.nonce, text: text, timer: setTimeout(() => disarm(btn), Math.max(0.5, ttl - 0.5) * 1000) });
        showReason(null, m.confirm.prompt + ' Press ' + label + ' again within ' + Math.floor(ttl - 0.5) + ' s.');
        return;
      }
      onDone(m);
    });
  }
  document.querySelectorAll('.mode').forEach((btn) => {
    btn.addEventListener('click', () => {
      const mode = Number(btn.dataset.mode), label = btn.textContent;
      sendConfirmed(btn, { cmd: 'set_mode', mode: mode }, label, null, (m) =>
        showReason(m.accepted, (m.accepted ? label + ': ' : label + ' refused: ') + m.message));
    });
  });
  $('rearm').addEventListener('click', () => sendConfirmed($('rearm'), { cmd: 'rearm' }, 'Re-arm', 'Press again to re-arm',
    (m) => showReason(m.accepted, 'Re-arm: ' + m.message)));
  $('release').addEventListener('click', () => sendConfirmed($('release'), { cmd: 'release_cable' }, 'Release cable',
    'Press again to release', (m) => showReason(m.accepted, 'Release cable: ' + m.message)));
  $('rec-start').addEventListener('click', () => send({ cmd: 'record', on: true }, (m) => showReason(m.accepted, 'Record start: ' + m.message)));
  $('rec-stop').addEventListener('click', () => send({ cmd: 'record', on: false }, (m) => showReason(m.accepted, 'Record stop: ' + m.message)));

  // ---- charts (uPlot) ---------------------------------------------------------------------
  const charts = {};
  const AXIS_FONT = '600 11px DejaVu Sans';
  function axisSize(self, values, axisIdx, cycleNum) {   // fit the longest tick label (uPlot's own recipe)
    const axis = self.axes[axisIdx];
    if (cycleNum > 1) return axis._size;
    let size = axis.ticks.size + axis.gap;
    const longest = (values || []).reduce((acc, v) => (v.length > acc.length ? v : acc), '');
    if (longest !== '') { self.ctx.font = axis.font[0]; size += self.ctx.measureText(longest).width / devicePixelRatio; }
    return Math.ceil(size);
  }
  function makeChart(id, series, scales) {
    const el = document.querySelector('#' + id + ' .plot');
    const data = [[]].concat(series.map(() => []));
    const opts = {
      width: Math.max(100, el.clientWidth), height: Math.max(60, el.clientHeight),
      legend: { show: false }, cursor: { show: false }, pxAlign: 1,
      scales: Object.assign({ x: { time: true } }, scales || {}),
      axes: [
        { stroke: '#000', grid: { stroke: '#bbb', width: 1 }, ticks: { stroke: '#000' }, font: AXIS_FONT, size: 22,
          values: (u, splits) => {   // UTC clock time; tenths when the ticks are closer than a second
            const sub = splits.length > 1 && splits[1] - splits[0] < 1;
            return splits.map((t) => new Date(t * 1000).toISOString().substring(sub ? 14 : 11, sub ? 21 : 19));
          } },
        { stroke: '#000', grid: { stroke: '#bbb', width: 1 }, ticks: { stroke: '#000' }, font: AXIS_FONT, size: axisSize, scale: series[0].scale || 'y' },
      ],
      series: [{}].concat(series.map((s, i) => ({ label: s.label, stroke: s.color || COLORS[i], width: 2, scale: s.scale || 'y',
        spanGaps: true, points: { show: false } }))),
    };
    if (series.some((s) => s.scale === 'y2')) {
      opts.axes.push({ side: 1, stroke: COLORS[1], grid: { show: false }, ticks: { stroke: COLORS[1] }, font: AXIS_FONT, size: axisSize, scale: 'y2' });
    }
    const u = new uPlot(opts, data, el);
    charts[id] = { u, data, el, dirty: false };
    new ResizeObserver(() => u.setSize({ width: Math.max(100, el.clientWidth), height: Math.max(60, el.clientHeight) })).observe(el);
  }
  makeChart('c-length', [{ label: 'length m' }]);
  makeChart('c-speed', [{ label: 'speed m/s' }, { label: 'tension N', scale: 'y2' }]);
  makeChart('c-current', [{ label: 'main A' }, { label: 'storage A' }]);
  makeChart('c-voltage', [{ label: 'main V' }, { label: 'storage V' }, { label: 'battery V' }]);
  makeChart('c-power', [{ label: 'electrical W' }, { label: 'mechanical W' }]);
  makeChart('c-pitch', [{ label: 'pitch °' }, { label: 'set-point °' }]);
  makeChart('c-air', [{ label: 'airspeed m/s' }, { label: 'altitude m', scale: 'y2' }]);

  function push(id, t, values) {
    const c = charts[id];
    c.data[0].push(t);
    values.forEach((v, i) => c.data[i + 1].push(v === undefined ? null : v));
    let drop = 0;
    while (drop < c.data[0].length && c.data[0][drop] < t - WINDOW_S) drop++;
    if (drop) c.data.forEach((a) => a.splice(0, drop));
    c.dirty = true;
  }
  function redraw() {
    for (const id in charts) { const c = charts[id]; if (c.dirty) { c.u.setData(c.data); c.dirty = false; } }
  }

  // ---- frames -----------------------------------------------------------------------------
  const fmt = (v, d) => (v === null || v === undefined || Number.isNaN(v)) ? '—' : Number(v).toFixed(d);
  const setText = (id, text) => { const e = $(id); if (e && e.textContent !== text) e.textContent = text; };
  let lastWinchSeq = -1, lastGliderSeq = -1;

  function onHello(m) {
    K.hello = m;
    applyFlags(m);
    $('sp-node').textContent = m.controller_node ? 'of ' + m.controller_node : '';
    renderParams(m.params || []);
  }

  K.send = send;                  // field.js: the field day's panel (checklist, cable length)
  function onFrame(f) {
    K.frames++; K.lastFrame = f; K.lastFrameAt = performance.now();
    if (K.onFrame) K.onFrame(f);
    if (f.seq !== undefined && ws && ws.readyState === 1) ws.send('{"ack":' + f.seq + '}');   // flow control
    applyFlags(f);
    const t = f.t;
    const w = f.winch, g = f.glider, c = f.controller;
    if (w && f.winch_seq !== lastWinchSeq) {
      lastWinchSeq = f.winch_seq;
      setText('v-cable_length_m', fmt(w.cable_length_m, 2));
      setText('v-cable_speed_mps', fmt(w.cable_speed_mps, 2));
      setText('v-tension_n', fmt(w.tension_n, 1));
      setText('v-main_current_a', fmt(w.main_current_a, 1));
      setText('v-storage_current_a', fmt(w.storage_current_a, 1));
      setText('v-main_voltage_v', fmt(w.main_voltage_v, 1));
      setText('v-storage_voltage_v', fmt(w.storage_voltage_v, 1));
      setText('v-battery_voltage_v', fmt(w.battery_voltage_v, 1));
      setText('v-elec_power_w', fmt(w.elec_power_w, 0));
      setText('v-mech_power_w', fmt(w.mech_power_w, 0));
      setText('v-mech_energy_kj', fmt(w.mech_energy_j / 1000, 2));
      setText('v-elec_energy_kj', fmt(w.elec_energy_j / 1000, 2));
      setText('v-estimator', (w.estimator || '?') + (w.valid ? '' : ' (not converged)'));
      push('c-length', t, [w.cable_length_m]);
      push('c-speed', t, [w.cable_speed_mps, w.tension_n]);
      push('c-current', t, [w.main_current_a, w.storage_current_a]);
      push('c-voltage', t, [w.main_voltage_v, w.storage_voltage_v, w.battery_voltage_v]);
      push('c-power', t, [w.elec_power_w, w.mech_power_w]);
    }
    if (g && f.glider_seq !== lastGliderSeq) {
      lastGliderSeq = f.glider_seq;
      const sp = (c && c.pitch_setpoint_rad !== null) ? c.pitch_setpoint_rad : g.pitch_setpoint_rad;
      setText('v-pitch_deg', fmt(g.pitch_rad * DEG, 1));
      setText('v-pitch_setpoint_deg', fmt(sp === null ? null : sp * DEG, 1));
      setText('v-airspeed_mps', fmt(g.airspeed_mps, 1));
      setText('v-altitude_m', fmt(g.altitude_m, 1));
      push('c-pitch', t, [g.pitch_rad === null ? null : g.pitch_rad * DEG, sp === null ? null : sp * DEG]);
      push('c-air', t, [g.airspeed_mps, g.altitude_m]);
    }
    const ages = f.ages || {};
    const wAge = ages['/winch/state'], gAge = ages['/glider/state'];
    ['c-length', 'c-speed', 'c-current', 'c-voltage', 'c-power'].forEach((id) =>
      $(id).classList.toggle('stale', wAge === null || wAge === undefined || wAge > STALE_S));
    ['c-pitch', 'c-air'].forEach((id) => $(id).classList.toggle('stale', gAge === null || gAge === undefined || gAge > STALE_S));
    const AGE_LABEL = { '/winch/state': 'winch', '/glider/state': 'glider', '/controller/status': 'controller' };
    setText('v-ages', Object.keys(ages).map((k) => (AGE_LABEL[k] || k) + ' ' + (ages[k] === null ? '—' : fmt(ages[k], 1) + ' s')).join(' · '));
    redraw();
    renderController(c);
    renderHealth(f.health);
    renderRecorder(f.recorder);
    if (f.params) renderParams(f.params);
  }

  function renderController(c) {
    document.querySelectorAll('.mode').forEach((b) => b.classList.toggle('current', !!c && Number(b.dataset.mode) === c.mode));
    setText('mode-name', c ? c.mode_name : 'no controller');
    $('mode-now').classList.toggle('fault', !!c && c.mode_name === 'FAULT');
    setText('phase', c ? c.phase : '');
    setText('mode-time', c && c.time_in_mode_s !== null ? fmt(c.time_in_mode_s, 1) + ' s' : '');
    setText('v-cycle_count', c ? String(c.cycle_count) : '—');
    const body = document.querySelector('#cycles tbody');
    const rows = c ? c.cycles.slice(-5).reverse() : [];
    const html = rows.map((y) => '<tr><td>' + y.index + '</td><td>' + fmt(y.duration_s, 1) + '</td><td>' +
      fmt(y.mech_energy_j / 1000, 2) + '</td><td>' + fmt(y.elec_energy_j / 1000, 2) + '</td><td>' + fmt(y.mean_mech_power_w, 0) +
      '</td><td>' + fmt(y.mean_elec_power_w, 0) + '</td><td>' + fmt(y.efficiency * 100, 0) + '</td></tr>').join('') ||
      '<tr><td colspan="7" class="none">no completed cycle yet</td></tr>';
    if (body.innerHTML !== html) body.innerHTML = html;
  }

  const esc = (s) => String(s === null || s === undefined ? '' : s).replace(/[&<>"']/g, (ch) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[ch]));
  function renderHealth(h) {
    if (!h) return;
    const html = '<colgroup><col class="l"><col class="n"><col><col class="a"></colgroup>' + h.components.map((e) => '<tr class="' + (e.up ? 'up' : 'down') + '" data-key="' + e.key + '"><td><span class="lvl ' + e.level + '">' +
      (e.up ? e.level.toUpperCase() : 'DOWN') + '</span></td><td>' + esc(e.label) + '</td><td class="msg" title="' + esc(e.message) + '">' +
      esc(e.message) + '</td><td>' + (e.data_age_s !== null ? fmt(e.data_age_s, 1) + ' s' : '') + '</td></tr>').join('');
    const t = $('health');
    if (t.innerHTML !== html) t.innerHTML = html;
    const al = h.alarms.map((a) => '<li class="' + a.level + '">' + esc(a.source) + ': ' + esc(a.text) + '</li>').join('') || '<li class="none">no alarms</li>';
    const ul = $('alarms');
    if (ul.innerHTML !== al) ul.innerHTML = al;
  }

  function renderRecorder(r) {
    if (!r) return;
    const s = $('rec-state');
    let text = 'recorder not running';
    if (r.up) {
      text = (r.recording ? '● REC ' : 'not recording ') + (r.bag ? r.bag : '') + (r.size ? ' — ' + r.size : '') +
        (r.recording || !r.message ? '' : ' (' + r.message + ')');
    }
    s.classList.toggle('on', !!(r.up && r.recording));
    setText('rec-state', text);
    // start/stop only when the recorder offers its service (std_srvs/SetBool /recorder/record)
    $('rec-start').hidden = $('rec-stop').hidden = !r.service;
  }

  // ---- set-points -------------------------------------------------------------------------
  let paramNames = '';
  const params = {};
  function checkValue(p, raw) {   // the same rules as kite_control/console/params.py check_value
    const unit = p.unit ? ' ' + p.unit : '';
    const text = String(raw).trim();
    if (!/^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(text)) return [null, p.name + ' = "' + text + '" is not a number: allowed ' + p.allowed];
    const v = Number(text);
    if (!Number.isFinite(v)) return [null, p.name + ' = ' + text + ' is not a finite number'];
    if (p.type === 'int' && !Number.isInteger(v)) return [null, p.name + ' = ' + text + ' is not a whole number: allowed ' + p.allowed];
    if ((p.min !== null && v < p.min) || (p.max !== null && v > p.max)) return [null, p.name + ' = ' + text + unit + ' is out of range: allowed ' + p.allowed];
    if (p.step && p.min !== null) { const k = (v - p.min) / p.step; if (Math.abs(k - Math.round(k)) > 1e-6) return [null, p.name + ' = ' + text + unit + ' is not on the step: allowed ' + p.allowed]; }
    return [v, null];
  }
  // Pitches are radians on the wire and degrees for the operator (the thesis quotes 20°, 1°, -3°).
  function view(p) {
    if (p.unit !== 'rad') return p;
    const lo = p.min === null ? null : p.min * DEG, hi = p.max === null ? null : p.max * DEG;
    return Object.assign({}, p, { unit: '°', min: lo, max: hi, step: p.step ? p.step * DEG : 0, scale: DEG,
      allowed: '[' + (lo === null ? '-inf' : lo.toFixed(1)) + ', ' + (hi === null ? 'inf' : hi.toFixed(1)) + ']°' });
  }
  function fromView(p, v) {   // back to the node's unit, snapped onto a bound that rounding moved past
    if (p.unit !== 'rad') return v;
    let r = v / DEG;
    if (p.min !== null && r < p.min && p.min - r < 1e-9) r = p.min;
    if (p.max !== null && r > p.max && r - p.max < 1e-9) r = p.max;
    return r;
  }
  const shown = (p, v) => (v === null || v === undefined) ? '' : String(+(p.unit === 'rad' ? v * DEG : v).toFixed(p.unit === 'rad' ? 2 : 4));
  function renderParams(list) {
    const names = list.map((p) => p.name).join(',');
    list.forEach((p) => { params[p.name] = p; });
    const body = document.querySelector('#setpoints tbody');
    if (names !== paramNames) {
      paramNames = names;
      body.innerHTML = list.length ? '' : '<tr><td class="none">controller parameters not available</td></tr>';
      list.forEach((p) => {
        const tr = document.createElement('tr');
        tr.dataset.name = p.name;
        const pv = view(p);
        tr.innerHTML = '<td title="' + esc(p.name + ': ' + p.description) + '">' + esc(p.label) + '</td><td><input type="text" inputmode="decimal" name="' + esc(p.name) +
          '" autocomplete="off"></td><td>' + esc(pv.unit) + '</td><td class="range">' + esc(pv.allowed) +
          '</td><td><button type="button" class="cmd small set">Set</button></td>';
        const msg = document.createElement('tr');
        msg.className = 'msg'; msg.hidden = true; msg.dataset.for = p.name;
        msg.innerHTML = '<td colspan="5"></td>';
        body.appendChild(tr); body.appendChild(msg);
        const input = tr.querySelector('input');
        input.addEventListener('input', () => { input.classList.add('dirty'); input.classList.remove('invalid'); });
        input.addEventListener('keydown', (e) => { if (e.key === 'Enter') submitParam(p.name); });
        tr.querySelector('.set').addEventListener('click', () => submitParam(p.name));
      });
      applyFlags(flags);
    }
    list.forEach((p) => {
      const tr = body.querySelector('tr[data-name="' + CSS.escape(p.name) + '"]');
      if (!tr) return;
      const input = tr.querySelector('input');
      if (!input.classList.contains('dirty') && document.activeElement !== input) input.value = shown(p, p.value);
    });
  }
  function paramMessage(name, ok, text) {
    const row = document.querySelector('#setpoints tr.msg[data-for="' + CSS.escape(name) + '"]');
    row.hidden = false; row.className = 'msg ' + (ok ? 'ok' : 'err');
    row.firstChild.textContent = text;
  }
  function submitParam(name) {
    const p = params[name];
    const input = document.querySelector('#setpoints input[name="' + CSS.escape(name) + '"]');
    const [shownV, reason] = checkValue(view(p), input.value);
    if (reason) { input.classList.add('invalid'); paramMessage(name, false, 'refused: ' + reason); return; }
    const v = fromView(p, shownV);
    send({ cmd: 'set_param', name: name, value: v }, (m) => {
      if (m.accepted) { input.classList.remove('dirty', 'invalid'); p.value = v; paramMessage(name, true, 'set: ' + m.message); }
      else { input.classList.add('invalid'); paramMessage(name, false, 'refused by the node: ' + m.message); }
    });
  }

  connect();
})();
