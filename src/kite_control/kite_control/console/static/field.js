// The field day's panel: the pre-flight checklist before LAUNCH, and the cable-length reference.
// The console node refuses LAUNCH itself when the profile requires a passed checklist; this only shows why.
'use strict';
(function () {
  const K = window.kiteConsole;
  const $ = (id) => document.getElementById(id);
  const esc = (s) => String(s === undefined || s === null ? '' : s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[c]));
  let lastKey = '';

  function renderChecklist(fd) {
    const r = fd.preflight || {};
    const key = JSON.stringify([r.time, r.found, fd.launch_block, fd.require_preflight]);
    if (key === lastKey) return;
    lastKey = key;
    const body = $('preflight').tBodies[0];
    if (!r.found) {
      body.innerHTML = '<tr><td class="none">' + esc(r.error || 'no checklist') + '</td></tr>';
    } else {
      body.innerHTML = r.checks.map((c) => '<tr class="pf-' + esc(c.status).toLowerCase() + '"><th>' + esc(c.name) +
        '</th><td>' + esc(c.status) + '</td><td>' + esc(c.reason) + (c.fix ? '<br><i>fix: ' + esc(c.fix) + '</i>' : '') +
        '</td></tr>').join('');
    }
    const state = !r.found ? 'none' : (r.passed ? 'PASS' : 'FAIL') + ', ' + Math.round((r.age_s || 0) / 60) + ' min ago';
    $('pf-state').textContent = '(' + state + (fd.require_preflight ? ', required' : '') + ')';
    const launch = document.querySelector('button.mode[data-mode="1"]');
    if (launch) {
      launch.classList.toggle('blocked', !!fd.launch_block);
      launch.title = fd.launch_block || '';
    }
  }

  function renderCable(fd) {
    const c = fd.cable || {};
    $('cable-length').textContent = c.length_m === undefined || c.length_m === null ? '—' : c.length_m;
    $('cable-unverified').hidden = !c.unverified;
    $('cable-unverified').title = c.restored_from || '';
    $('cable-confirm').hidden = !c.unverified;
  }

  K.onFrame = (f) => {
    if (!f.field) return;
    renderChecklist(f.field);
    renderCable(f.field);
  };

  function reply(m) {
    const r = $('reason');
    if (r) { r.textContent = 'Cable length: ' + m.message; r.className = m.accepted ? 'accepted' : 'refused'; }
  }
  $('cable-set-btn').addEventListener('click', () => {
    const v = parseFloat($('cable-set').value);
    if (!Number.isFinite(v)) { reply({ accepted: false, message: 'set_cable_length: type the length paid out, m' }); return; }
    K.send({ cmd: 'set_cable_length', length_m: v }, reply);
  });
  $('cable-confirm').addEventListener('click', () => K.send({ cmd: 'set_cable_length', confirm: true }, reply));
})();
