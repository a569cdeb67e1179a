// cogstereo's page: plain JavaScript, no build step, nothing loaded from elsewhere.
'use strict';

// This run's token, put in the page by the server: every request of the page's scripts carries
// it in a header, which no other site's form or image can set. The page's images and its
// event stream carry it in the page's cookie.
const TOKEN = document.querySelector('meta[name="cogstereo-token"]').content;
const COLOURS = ['#e6194b', '#3cb44b', '#4363d8', '#f58231', '#911eb4', '#42d4f4', '#f032e6', '#9a6324'];

const state = {
  source: null, frame: 0, frames: 1, playing: false, result: null,
  box: null, drag: null, images: { left: new Image(), right: new Image() }, loadedFrame: -1,
};

async function api(path, options = {}) {
  const res = await fetch(path, { ...options, headers: { ...(options.headers || {}), 'x-cogstereo-token': TOKEN } });
  const text = await res.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch (_) { body = text; }
  if (!res.ok) throw new Error((body && body.error) || res.statusText);
  return body;
}

const $ = (id) => document.getElementById(id);
const fmt = (x, d = 2) => (x === null || x === undefined) ? '–' : Number(x).toFixed(d);
const colour = (track) => COLOURS[(track - 1 + COLOURS.length) % COLOURS.length];

function say(id, text, error = false) {
  const el = $(id);
  el.textContent = text;
  el.classList.toggle('error', error);
}

// ---- pages ----
function show(page) {
  document.querySelectorAll('nav button').forEach((b) => b.classList.toggle('active', b.dataset.page === page));
  document.querySelectorAll('.page').forEach((p) => p.classList.toggle('active', p.id === 'page-' + page));
  if (page === 'knowledge') loadKnowledge();
  if (page === 'inspect') fillInspectChoices();
  if (page === 'teach') drawTeach();
}
document.querySelectorAll('nav button').forEach((b) => b.addEventListener('click', () => show(b.dataset.page)));

// ---- frames ----
function loadImages(frame) {
  if (state.loadedFrame === frame) return Promise.resolve();
  const load = (img, side) => new Promise((ok, fail) => {
    img.onload = ok; img.onerror = () => fail(new Error('frame image did not load'));
    img.src = `/api/frames/${frame}.png?side=${side}`;
  });
  return Promise.all([load(state.images.left, 'left'), load(state.images.right, 'right')]).then(() => { state.loadedFrame = frame; });
}

// While playing, frames can come faster than their images load. A new load would abort the one
// in flight (and strand its promise), so one frame is shown at a time and only the newest
// result that arrived meanwhile is shown next: older ones are dropped, as a player drops frames.
let showing = false;
let waiting = null;
async function showResult(result) {
  if (showing) { waiting = result; return; }
  showing = true;
  try {
    await render(result);
  } finally {
    showing = false;
  }
  if (waiting) {
    const next = waiting;
    waiting = null;
    await showResult(next);
  }
}

async function render(result) {
  await loadImages(result.frame);
  state.result = result;
  state.frame = result.frame;
  $('seek').value = result.frame;
  $('frame-label').textContent = `frame ${result.frame + 1} of ${state.frames}` + (result.time != null ? ` (${fmt(result.time)} s)` : '');
  $('teach-frame').textContent = `frame ${result.frame + 1} of ${state.frames}`;
  $('ms').textContent = `${fmt(result.ms, 0)} ms per frame`;
  drawLive();
  drawTeach();
  fillTable('live-table', result);
  fillTable('teach-table', result);
  fillInspectChoices();
}

async function gotoFrame(frame) {
  try {
    const result = await api(`/api/frames/${frame}/detections`);
    await showResult(result);
  } catch (e) { say('teach-message', e.message, true); }
}

function drawBox(ctx, r, stroke, text, width) {
  ctx.lineWidth = width; ctx.strokeStyle = stroke;
  ctx.strokeRect(r[0], r[1], r[2], r[3]);
  if (!text) return;
  const size = Math.max(12, Math.round(ctx.canvas.width / 55));
  ctx.font = `600 ${size}px system-ui, sans-serif`;
  const w = ctx.measureText(text).width + 8;
  const y = r[1] >= size + 6 ? r[1] - size - 6 : r[1] + r[3];
  // Moved left as far as needed to stay whole on the image (a box near its right edge).
  const x = Math.max(0, Math.min(r[0], ctx.canvas.width - w));
  ctx.fillStyle = stroke; ctx.fillRect(x, y, w, size + 6);
  ctx.fillStyle = '#fff'; ctx.fillText(text, x + 4, y + size + 1);
}

// The unit of the 3D points: the calibration's (mm for Middlebury, m for the other formats).
const unit = () => (state.source && state.source.unit) || '';
// Millimetres are shown whole; `d` decimals otherwise.
const distance = (v, d = 2) => (v === null || v === undefined) ? '–' : `${fmt(v, unit() === 'mm' ? 0 : d)} ${unit()}`.trim();

function caption(d) {
  const z = d.point ? ` Z=${distance(d.point[2])}` : '';
  return `#${d.track} ${d.label} P=${fmt(d.possibility)}${z}`;
}

function drawImageWithBoxes(canvas, img, boxes) {
  canvas.width = img.naturalWidth; canvas.height = img.naturalHeight;
  const ctx = canvas.getContext('2d');
  ctx.drawImage(img, 0, 0);
  const width = Math.max(2, Math.round(canvas.width / 300));
  for (const [r, c, t] of boxes) drawBox(ctx, r, c, t, width);
  return ctx;
}

// What a canvas shows, in words: for screen readers, and for the end-to-end test.
function describe(canvas, what, items) {
  canvas.setAttribute('aria-label', `${what}: ${items.length ? items.join('; ') : 'nothing'}`);
}

function drawLive() {
  const dets = state.result ? state.result.detections : [];
  const left = dets.map((d) => [d.rect, colour(d.track), caption(d)]);
  drawImageWithBoxes($('left'), state.images.left, left);
  describe($('left'), 'left camera, boxes found', left.map((b) => b[2]));
  const right = dets.filter((d) => d.match_rect).map((d) => [d.match_rect, colour(d.track), `#${d.track} ${d.label}${d.accepted ? '' : ' (unsure)'}`]);
  drawImageWithBoxes($('right'), state.images.right, right);
  describe($('right'), 'right camera, matched boxes', right.map((b) => b[2]));
  drawBirdseye(dets);
}

// Bird's-eye: X across, Z up, the camera at the bottom centre.
function drawBirdseye(dets) {
  const c = $('birdseye'), ctx = c.getContext('2d');
  ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, c.width, c.height);
  const pts = dets.filter((d) => d.point);
  const zmax = Math.max(1, ...pts.map((d) => d.point[2])) * 1.2;
  const sx = (x) => c.width / 2 + (x / zmax) * (c.width / 2);
  const sy = (z) => c.height - 24 - (z / zmax) * (c.height - 40);
  ctx.strokeStyle = '#d9dde4'; ctx.fillStyle = '#5b6475'; ctx.font = '12px system-ui';
  for (let k = 1; k <= 4; k++) {
    const z = (zmax * k) / 4;
    ctx.beginPath(); ctx.moveTo(0, sy(z)); ctx.lineTo(c.width, sy(z)); ctx.stroke();
    ctx.fillText(`Z ${distance(z, 1)}`, 4, sy(z) - 3);
  }
  // The X axis: the camera's left-right, at the camera's depth.
  ctx.fillText(`X (${unit() || 'calibration units'}) left ← → right`, 4, c.height - 30);
  ctx.fillStyle = '#1d2330';
  ctx.beginPath(); ctx.moveTo(c.width / 2, c.height - 24); ctx.lineTo(c.width / 2 - 8, c.height - 8); ctx.lineTo(c.width / 2 + 8, c.height - 8); ctx.fill();
  ctx.fillText('camera', c.width / 2 + 12, c.height - 10);
  if (!pts.length) { ctx.fillStyle = '#5b6475'; ctx.fillText(state.source && !state.source.calibrated ? 'no calibration: no 3D points' : 'no object located', 12, 20); }
  for (const d of pts) {
    ctx.fillStyle = colour(d.track);
    ctx.beginPath(); ctx.arc(sx(d.point[0]), sy(d.point[2]), 6, 0, 2 * Math.PI); ctx.fill();
    ctx.fillText(`#${d.track} ${d.label}`, sx(d.point[0]) + 9, sy(d.point[2]) + 4);
  }
  describe(c, 'seen from above, points', pts.map((d) =>
    `#${d.track} ${d.label} X=${distance(d.point[0])} Z=${distance(d.point[2])} at ${Math.round(sx(d.point[0]))},${Math.round(sy(d.point[2]))}`));
}

function fillTable(id, result) {
  const body = $(id).querySelector('tbody');
  body.innerHTML = '';
  if (!result.detections.length) {
    const tr = body.insertRow(); const td = tr.insertCell(); td.colSpan = 6;
    td.textContent = 'Nothing found on this frame.';
  }
  result.detections.forEach((d, k) => {
    const tr = body.insertRow();
    tr.dataset.label = d.label;
    tr.dataset.track = d.track;
    tr.dataset.rect = d.rect.join(',');
    tr.dataset.match = d.match_rect ? d.match_rect.join(',') : '';
    [`#${d.track}`, d.label, fmt(d.possibility), d.point ? distance(d.point[2]) : '–',
      d.disparity == null ? 'none' : `${fmt(d.disparity, 1)} px ${d.accepted ? 'accepted' : 'unsure'}`]
      .forEach((t) => { tr.insertCell().textContent = t; });
    const cell = tr.insertCell();
    const inspect = document.createElement('button');
    inspect.textContent = 'Inspect';
    inspect.addEventListener('click', () => { show('inspect'); $('inspect-select').value = k; runInspect(); });
    cell.appendChild(inspect);
    if (id === 'teach-table') {
      const not = document.createElement('button');
      not.textContent = 'Not this';
      not.title = `Teach that this box is not "${d.label}" (a counter-example)`;
      not.addEventListener('click', () => teach(d.label, d.rect, true));
      cell.appendChild(not);
    }
  });
}

// ---- player ----
$('play').addEventListener('click', () => api('/api/player', {
  method: 'POST', headers: { 'content-type': 'application/json' },
  body: JSON.stringify({ action: state.playing ? 'pause' : 'play' }),
}).then((p) => {
  setPlayer(p);
  // Paused: show the frame the player stopped on (a frame processed after it is not kept).
  if (!p.playing) return gotoFrame(p.frame);
}).catch((e) => say('teach-message', e.message, true)));
$('step').addEventListener('click', () => control({ action: 'step' }));
$('seek').addEventListener('change', (e) => control({ action: 'seek', frame: Number(e.target.value) }));
$('teach-prev').addEventListener('click', () => control({ action: 'seek', frame: Math.max(0, state.frame - 1) }));
$('teach-next').addEventListener('click', () => control({ action: 'step' }));

async function control(cmd) {
  try {
    const p = await api('/api/player', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(cmd) });
    setPlayer(p);
    await gotoFrame(p.frame);
  } catch (e) { say('teach-message', e.message, true); }
}

function setPlayer(p) {
  state.playing = p.playing;
  state.frames = p.frames;
  $('seek').max = Math.max(0, p.frames - 1);
  // Plain text: a pause symbol is missing from many fonts.
  $('play').textContent = p.playing ? 'Pause' : '▶ Play';
  $('learn').disabled = p.playing || !state.box;
  $('teach-box').textContent = p.playing ? 'Pause the video to draw a box.' : boxText();
}

// ---- teach ----
const teachCanvas = $('teach-canvas');
function canvasPoint(e) {
  const r = teachCanvas.getBoundingClientRect();
  const x = Math.round((e.clientX - r.left) * teachCanvas.width / r.width);
  const y = Math.round((e.clientY - r.top) * teachCanvas.height / r.height);
  return [Math.max(0, Math.min(teachCanvas.width, x)), Math.max(0, Math.min(teachCanvas.height, y))];
}
function boxText() {
  return state.box ? `Box: x ${state.box[0]}, y ${state.box[1]}, ${state.box[2]} × ${state.box[3]} px. Now type a name and press Learn.` : 'No box drawn yet.';
}
teachCanvas.addEventListener('mousedown', (e) => { if (!state.playing) { state.drag = canvasPoint(e); state.box = null; } });
teachCanvas.addEventListener('mousemove', (e) => {
  if (!state.drag) return;
  const [x, y] = canvasPoint(e), [x0, y0] = state.drag;
  state.box = [Math.min(x, x0), Math.min(y, y0), Math.abs(x - x0), Math.abs(y - y0)];
  drawTeach();
});
window.addEventListener('mouseup', () => {
  if (!state.drag) return;
  state.drag = null;
  if (state.box && (state.box[2] < 8 || state.box[3] < 8)) state.box = null;
  $('teach-box').textContent = boxText();
  $('learn').disabled = state.playing || !state.box;
  drawTeach();
});

function drawTeach() {
  if (!state.images.left.naturalWidth) return;
  const dets = state.result ? state.result.detections : [];
  const ctx = drawImageWithBoxes(teachCanvas, state.images.left, dets.map((d) => [d.rect, colour(d.track), caption(d)]));
  if (state.box) {
    ctx.setLineDash([8, 6]);
    drawBox(ctx, state.box, '#ffd400', 'new box', Math.max(2, Math.round(teachCanvas.width / 250)));
    ctx.setLineDash([]);
  }
}

$('learn').addEventListener('click', () => {
  const label = $('label').value.trim();
  if (!label) { say('teach-message', 'Type a name for the object first.', true); return; }
  teach(label, state.box, false);
});

async function teach(label, rect, negative) {
  const form = new FormData();
  form.append('frame', String(state.frame));
  form.append('label', label);
  form.append('rect', rect.join(','));
  if (negative) form.append('negative', 'true');
  say('teach-message', negative ? `Learning that this is not "${label}"…` : `Learning "${label}"…`);
  $('learn').disabled = true;
  try {
    const a = await api('/api/learn', { method: 'POST', body: form });
    const l = a.learnt;
    const counter = l.counter_examples ? `, and ${l.counter_examples.samples} look-alike(s) elsewhere as counter-examples` : '';
    say('teach-message', negative
      ? `Learnt: this box is not "${label}" (session ${l.session}).`
      : `Learnt "${label}" from ${l.samples} samples made from your box (session ${l.session})${counter}.`);
    state.box = null; $('teach-box').textContent = boxText();
    if (a.detections) await showResult(a.detections);
    loadLabels();
  } catch (e) { say('teach-message', e.message, true); }
  $('learn').disabled = state.playing || !state.box;
}

$('undo').addEventListener('click', async () => {
  try {
    const c = await api('/api/undo', { method: 'POST' });
    say('teach-message', c.done.charAt(0).toUpperCase() + c.done.slice(1) + '.');
    await gotoFrame(state.frame); loadLabels();
  } catch (e) { say('teach-message', e.message, true); }
});

async function loadLabels() {
  const list = await api('/api/entities');
  $('labels').innerHTML = '';
  for (const e of list) { const o = document.createElement('option'); o.value = e.label; $('labels').appendChild(o); }
  return list;
}

// ---- knowledge ----
async function loadKnowledge() {
  const root = $('entities');
  try {
    const list = await loadLabels();
    root.innerHTML = list.length ? '' : '<p class="note">Nothing learnt yet: teach an object on the Teach page.</p>';
    for (const summary of list) {
      const e = await api(`/api/entities/${encodeURIComponent(summary.label)}`);
      root.appendChild(entityCard(e));
    }
  } catch (err) { root.textContent = err.message; }
}

function el(tag, cls, text) {
  const x = document.createElement(tag);
  if (cls) x.className = cls;
  if (text !== undefined) x.textContent = text;
  return x;
}

function entityCard(e) {
  const card = el('div', 'entity');
  card.dataset.label = e.label;
  const pos = e.sessions.filter((s) => !s.negative).length;
  card.appendChild(el('h3', null, e.label));
  card.appendChild(el('p', 'note', `${pos} lesson(s), ${e.sessions.length - pos} counter-example session(s)` + (e.notes ? ` · ${e.notes}` : '')));
  const bar = el('div', 'controls');
  const name = el('input'); name.placeholder = 'new name'; name.setAttribute('aria-label', `new name for ${e.label}`);
  const rename = el('button', null, 'Rename');
  rename.addEventListener('click', () => change(`/api/entities/${encodeURIComponent(e.label)}/rename`, 'POST', { to: name.value.trim() }));
  const forget = el('button', null, 'Forget this object');
  forget.addEventListener('click', () => { if (confirm(`Forget "${e.label}" and all its lessons?`)) change(`/api/entities/${encodeURIComponent(e.label)}`, 'DELETE'); });
  bar.append(name, rename, forget);
  card.appendChild(bar);
  for (const s of e.sessions) {
    const div = el('div', 'session');
    const head = el('div', 'controls');
    const kind = el('span', s.negative ? 'kind-counter' : null, s.negative ? 'counter-example' : 'lesson');
    head.append(el('b', null, `Session ${s.id}`), kind,
      el('span', 'note', `${s.samples.length} sample(s) · ${new Date(s.created).toLocaleString()} · preset ${s.preset}`));
    const f = el('button', null, 'Forget session');
    f.addEventListener('click', () => change(`/api/sessions/${s.id}`, 'DELETE'));
    head.appendChild(f);
    div.appendChild(head);
    const samples = el('div', 'samples');
    s.samples.forEach((x, j) => {
      const cell = el('div', 'sample');
      const img = el('img');
      img.alt = 'thumbnail not available';
      img.loading = 'lazy';
      img.src = `/api/sessions/${s.id}/samples/${j}`;
      cell.appendChild(img);
      cell.appendChild(el('div', null, x.crop ? `crop ${x.crop.join(', ')}` : 'whole image'));
      cell.appendChild(el('div', null, x.source));
      samples.appendChild(cell);
    });
    div.appendChild(samples);
    card.appendChild(div);
  }
  return card;
}

async function change(path, method, body) {
  try {
    await api(path, body ? { method, headers: { 'content-type': 'application/json' }, body: JSON.stringify(body) } : { method });
    await loadKnowledge();
  } catch (e) { alert(e.message); }
}

// ---- inspect ----
function fillInspectChoices() {
  const sel = $('inspect-select');
  const before = sel.value;
  sel.innerHTML = '';
  (state.result ? state.result.detections : []).forEach((d, k) => {
    const o = document.createElement('option'); o.value = k; o.textContent = caption(d); sel.appendChild(o);
  });
  if (before && Number(before) < sel.options.length) sel.value = before;
  say('inspect-message', sel.options.length ? '' : 'Nothing found on this frame: teach an object first, or go to another frame.');
}
$('inspect-go').addEventListener('click', runInspect);

async function runInspect() {
  const k = $('inspect-select').value;
  if (k === '') return;
  say('inspect-message', 'Computing…');
  try {
    const r = await api(`/api/frames/${state.frame}/inspect?detection=${k}`);
    drawHeat(r);
    drawScan(r);
    drawVotes(r);
    const body = $('numbers').querySelector('tbody');
    body.innerHTML = '';
    for (const n of r.numbers) { const tr = body.insertRow(); [n.name, n.value, n.meaning].forEach((t) => { tr.insertCell().textContent = t; }); }
    say('inspect-message', `Detection ${caption(r.detection)} on frame ${r.frame + 1}.`);
  } catch (e) { say('inspect-message', e.message, true); }
}

function drawHeat(r) {
  const c = $('heat');
  const ctx = drawImageWithBoxes(c, state.images.left, []);
  ctx.fillStyle = 'rgba(0,0,0,0.6)'; ctx.fillRect(0, 0, c.width, c.height);
  const h = r.heat;
  // Scaled to the most alike window, so that the shape shows however sure the best one is.
  const top = Math.max(1e-9, ...h.values);
  for (let row = 0; row < h.rows; row++) for (let col = 0; col < h.cols; col++) {
    const p = h.values[row * h.cols + col] / top;
    if (p < 0.05) continue;
    ctx.fillStyle = `rgba(255, ${Math.round(60 + 195 * p)}, 0, ${0.25 + 0.7 * p})`;
    ctx.fillRect(col * h.step + h.window[0] / 2 - h.step / 2, row * h.step + h.window[1] / 2 - h.step / 2, h.step, h.step);
  }
  drawBox(ctx, r.detection.rect, '#00e5ff', `${r.detection.label} P=${fmt(r.detection.possibility)}`, Math.max(2, Math.round(c.width / 300)));
  $('heat-scale').textContent = `Colour scale: the most alike window (possibility ${fmt(top)}) is the brightest yellow; dark means not alike.`;
}

function plotFrame(ctx, c, xmax, ymax, xlabel, ylabel) {
  ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, c.width, c.height);
  const box = { l: 48, r: c.width - 12, t: 12, b: c.height - 36 };
  ctx.strokeStyle = '#5b6475'; ctx.strokeRect(box.l, box.t, box.r - box.l, box.b - box.t);
  ctx.fillStyle = '#5b6475'; ctx.font = '12px system-ui';
  ctx.fillText(xlabel, (box.l + box.r) / 2 - 40, c.height - 6);
  ctx.fillText('0', box.l - 4, box.b + 14); ctx.fillText(String(xmax), box.r - 16, box.b + 14);
  ctx.save(); ctx.translate(12, (box.t + box.b) / 2 + 40); ctx.rotate(-Math.PI / 2); ctx.fillText(ylabel, 0, 0); ctx.restore();
  ctx.fillText(fmt(ymax, ymax >= 10 ? 0 : 1), 18, box.t + 10);
  return { x: (v) => box.l + (v / Math.max(1, xmax)) * (box.r - box.l), y: (v) => box.b - (v / ymax) * (box.b - box.t), box };
}

function drawScan(r) {
  const c = $('scan'), ctx = c.getContext('2d');
  if (!r.scan) { ctx.clearRect(0, 0, c.width, c.height); ctx.fillText('not matched', 20, 20); return; }
  const s = r.scan, f = plotFrame(ctx, c, s.max_disparity, 1, 'shift (disparity, px)', 'how alike');
  const line = (values, stroke) => {
    ctx.strokeStyle = stroke; ctx.lineWidth = 2; ctx.beginPath();
    let started = false;
    values.forEach((v, d) => { if (v == null) return; const y = f.y(Math.max(0, v)); if (started) ctx.lineTo(f.x(d), y); else { ctx.moveTo(f.x(d), y); started = true; } });
    ctx.stroke();
  };
  line(s.forward, '#0b6bcb');
  line(s.zncc, '#f58231');
  marker(ctx, f, r.detection.disparity);
  ctx.font = '12px system-ui';
  ctx.fillStyle = '#0b6bcb'; ctx.fillText('feature match possibility (Eq. 21)', f.box.l + 8, f.box.t + 16);
  ctx.fillStyle = '#f58231'; ctx.fillText('grey-level correlation (ZNCC)', f.box.l + 8, f.box.t + 32);
}

function marker(ctx, f, d) {
  if (d == null) return;
  ctx.strokeStyle = '#b3261e'; ctx.setLineDash([5, 4]); ctx.beginPath();
  ctx.moveTo(f.x(d), f.box.t); ctx.lineTo(f.x(d), f.box.b); ctx.stroke(); ctx.setLineDash([]);
  ctx.fillStyle = '#b3261e';
  const text = `chosen ${fmt(d, 1)} px`, w = ctx.measureText(text).width;
  // Left of the marker when the right side has no room.
  ctx.fillText(text, f.x(d) + 4 + w > f.box.r ? f.x(d) - 4 - w : f.x(d) + 4, f.box.b - 6);
}

function drawVotes(r) {
  const c = $('votes'), ctx = c.getContext('2d');
  if (!r.scan) { ctx.clearRect(0, 0, c.width, c.height); return; }
  const v = r.scan.votes, top = Math.max(1, ...v);
  const f = plotFrame(ctx, c, Math.max(1, v.length - 1), top, 'shift (disparity, px)', 'pixels voting');
  ctx.fillStyle = '#3cb44b';
  const w = Math.max(1, (f.box.r - f.box.l) / Math.max(1, v.length));
  v.forEach((n, d) => { if (n) ctx.fillRect(f.x(d) - w / 2, f.y(n), w, f.box.b - f.y(n)); });
  marker(ctx, f, r.detection.disparity);
  ctx.fillStyle = '#5b6475';
  ctx.fillText(`${v.reduce((a, b) => a + b, 0)} of ${r.scan.pixels} pixels voted`, f.box.l + 8, f.box.t + 16);
}

// ---- live events ----
function listen() {
  const events = new EventSource('/api/events');
  events.onopen = () => status();
  events.onerror = () => { $('status').textContent = 'disconnected: retrying…'; };
  events.onmessage = (m) => {
    const e = JSON.parse(m.data);
    if (e.kind === 'frame' && state.playing) showResult(e);
    else if (e.kind === 'player') setPlayer(e);
    else if (e.kind === 'knowledge') {
      // Another tab (or this one) taught or forgot: the frame shown is looked at again.
      if (!state.playing) gotoFrame(state.frame);
      loadLabels();
      if ($('page-knowledge').classList.contains('active')) loadKnowledge();
    }
  };
}

function status() {
  const s = state.source;
  if (!s) return;
  $('status').textContent = `${s.kind}: ${s.frames} frame(s)${s.calibrated ? ` · distances in ${s.unit}` : ', no calibration (no 3D)'} · preset ${s.preset}`;
}

async function start() {
  try {
    state.source = await api('/api/source');
    status();
    setPlayer(await api('/api/player'));
    await gotoFrame((await api('/api/player')).frame);
    loadLabels();
    listen();
  } catch (e) { $('status').textContent = e.message; }
}
start();
