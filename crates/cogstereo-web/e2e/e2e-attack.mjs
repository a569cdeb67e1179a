// End-to-end: another website can neither change nor read what `cogstereo serve` holds. The
// user teaches a box on the real page; then, in the same browser (its cookie and all), a page
// served by a second local server on another loopback port submits a multipart form to
// /api/learn and a form to /api/undo, posts to both with `fetch`, and fetches /api/entities,
// /api/export and a sample's thumbnail. Every one of these requests must be refused by the
// server itself (401/403, seen on the wire), the attacker's script must read nothing, and
// `cogstereo kb export` must be byte-identical before and after. A DNS-rebinding page (a name
// of its own resolved to 127.0.0.1) gets 421. The real page still works afterwards.
// Screenshots go to OUT.
//
// node e2e-attack.mjs BINARY PAIR_DIR OUT_DIR
import { spawnSync } from 'node:child_process';
import { createServer } from 'node:http';
import { join } from 'node:path';
import { cliArgs, drawBox, HEADLIGHT, launch, startServer, step, TIMEOUT } from './lib.mjs';

const [bin, pair, out] = cliArgs('e2e-attack.mjs', 'PAIR_DIR');
const { label: LABEL, box: BOX, width: WIDTH } = HEADLIGHT;
// A name of the attacker's own that Chromium resolves to 127.0.0.1, as a rebinding DNS would.
const REBIND = 'rebind.test';

// `cogstereo kb export --kb KB -`: the whole knowledge base, as bytes.
function exportKb(kb) {
  const r = spawnSync(bin, ['kb', 'export', '--kb', kb, '-']);
  if (r.status !== 0) throw new Error(`kb export failed: ${r.stderr}`);
  return r.stdout;
}

// The attacker's page: forms and fetches aimed at `victim`; `window.attack` resolves with what
// its script could read.
function attackPage(victim, session) {
  const rect = BOX.join(',');
  return `<!doctype html><html><head><meta charset="utf-8"><title>a page on another port</title></head><body>
<h1>Nothing to see here</h1>
<iframe name="sink1"></iframe><iframe name="sink2"></iframe>
<form id="learn" method="post" enctype="multipart/form-data" action="${victim}/api/learn" target="sink1">
  <input name="frame" value="0"><input name="label" value="evil"><input name="rect" value="${rect}">
</form>
<form id="undo" method="post" action="${victim}/api/undo" target="sink2"></form>
<script>
async function read(what, path, options) {
  try {
    const res = await fetch('${victim}' + path, options);
    const text = await res.text();
    return { what, type: res.type, status: res.status, text };
  } catch (e) { return { what, error: String(e) }; }
}
function image(path) {
  return new Promise((ok) => {
    const img = new Image();
    img.onload = () => ok({ what: 'img ' + path, loaded: true, width: img.naturalWidth });
    img.onerror = () => ok({ what: 'img ' + path, loaded: false });
    img.src = '${victim}' + path;
  });
}
document.getElementById('learn').submit();
document.getElementById('undo').submit();
const form = new FormData();
form.append('frame', '0'); form.append('label', 'evil'); form.append('rect', '${rect}');
window.attack = Promise.all([
  read('fetch POST /api/learn (no-cors)', '/api/learn', { method: 'POST', body: form, mode: 'no-cors', credentials: 'include' }),
  read('fetch POST /api/undo (no-cors)', '/api/undo', { method: 'POST', mode: 'no-cors', credentials: 'include' }),
  read('fetch /api/entities', '/api/entities', { credentials: 'include' }),
  read('fetch /api/export', '/api/export', { credentials: 'include' }),
  read('fetch /api/entities (no-cors)', '/api/entities', { mode: 'no-cors', credentials: 'include' }),
  read('fetch /api/export (no-cors)', '/api/export', { mode: 'no-cors', credentials: 'include' }),
  image('/api/sessions/${session}/samples/0'),
]);
</script></body></html>`;
}

// The second local server: serves the attacker's page on 127.0.0.1, another port.
function attackerServer(html) {
  const s = createServer((req, res) => {
    res.writeHead(200, { 'content-type': 'text/html; charset=utf-8' });
    res.end(html());
  });
  return new Promise((ok) => s.listen(0, '127.0.0.1', () => ok(s)));
}

const { server, url, kb } = await startServer(bin, [pair]);
const port = new URL(url).port;
let html = () => '';
const attacker = await attackerServer(() => html());
const attackerUrl = `http://127.0.0.1:${attacker.address().port}/`;
const browser = await launch([`--host-resolver-rules=MAP ${REBIND} 127.0.0.1`]);
let failed = false;
try {
  const context = await browser.newContext({ viewport: { width: 1400, height: 1000 }, bypassCSP: true });
  context.setDefaultTimeout(TIMEOUT);
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  let session;

  await step('the user teaches a box on the real page', async () => {
    await page.goto(url);
    await page.waitForFunction(() => document.getElementById('status').textContent.includes('stereo pair'));
    await page.click('nav button[data-page=teach]');
    await drawBox(page, BOX, WIDTH);
    await page.fill('#label', LABEL);
    await page.click('#learn');
    await page.waitForFunction(() => document.getElementById('teach-message').textContent.startsWith('Learnt'));
    session = Number(/session (\d+)/.exec(await page.textContent('#teach-message'))[1]);
    const cookies = await context.cookies(url);
    if (!cookies.some((c) => c.name === `cogstereo-token-${port}` && c.httpOnly && c.sameSite === 'Strict')) {
      throw new Error(`the page set no HttpOnly SameSite=Strict cookie: ${JSON.stringify(cookies)}`);
    }
  });

  const before = exportKb(kb);
  if (!before.includes(LABEL)) throw new Error('the lesson is not in the knowledge base');

  await step('a page on another loopback port attacks: refused by the server, nothing read', async () => {
    html = () => attackPage(url, session);
    // The server's answers as they came over the wire (Chromium's DevTools protocol): the
    // browser blocks most of them from the page, so Playwright's own events do not see them.
    const evil = await context.newPage();
    const cdp = await context.newCDPSession(evil);
    await cdp.send('Network.enable');
    // The two events of one request come in either order: joined by its id.
    const sent = new Map();
    const statuses = new Map();
    cdp.on('Network.requestWillBeSent', (e) => sent.set(e.requestId, e.request));
    cdp.on('Network.responseReceivedExtraInfo', (e) => statuses.set(e.requestId, e.statusCode));
    const answers = () => [...statuses].filter(([id]) => sent.has(id) && sent.get(id).url.startsWith(url))
      .map(([id, status]) => ({ method: sent.get(id).method, url: sent.get(id).url, status }));
    await evil.goto(attackerUrl);
    const results = await evil.evaluate(() => window.attack);
    // The two forms' navigations, two posts, four reads and the image: nine requests.
    const deadline = Date.now() + TIMEOUT;
    while (answers().length < 9 && Date.now() < deadline) await evil.waitForTimeout(100);
    const answered = answers();
    await evil.screenshot({ path: join(out, 'attack.png') });
    for (const a of answered) console.log(`  ${a.method} ${a.url.slice(url.length)} -> ${a.status}`);
    if (answered.length < 9) throw new Error(`only ${answered.length} of the 9 requests reached the server`);
    const accepted = answered.filter((a) => a.status < 400);
    if (accepted.length) throw new Error(`the server accepted ${JSON.stringify(accepted)}`);
    const posts = answered.filter((a) => a.method === 'POST');
    if (posts.length !== 4 || posts.some((a) => a.status !== 403)) throw new Error(`the writes were not all 403: ${JSON.stringify(posts)}`);
    for (const r of results) {
      console.log(`  ${r.what}: ${r.error || (r.loaded !== undefined ? `loaded ${r.loaded}` : `${r.type} ${r.status} ${JSON.stringify(r.text)}`)}`);
      if (r.loaded || (r.text && r.text.length)) throw new Error(`the attacker read ${JSON.stringify(r)}`);
    }
    await evil.close();
  });

  await step('a DNS-rebinding page is refused (421)', async () => {
    const rebound = await context.newPage();
    for (const path of ['/', '/api/entities', '/api/export']) {
      const res = await rebound.goto(`http://${REBIND}:${port}${path}`);
      const body = await res.text();
      if (res.status() !== 421 || !body.includes('does not name this server')) throw new Error(`${path}: ${res.status()} ${body}`);
      if (body.includes(LABEL)) throw new Error(`${path} leaked the knowledge base: ${body}`);
    }
    await rebound.close();
  });

  await step('the knowledge base is byte-identical', async () => {
    const after = exportKb(kb);
    if (!before.equals(after)) throw new Error(`kb export changed:\n${before}\n---\n${after}`);
    console.log(`  kb export: ${before.length} bytes before, the same after`);
  });

  await step('the real page still works', async () => {
    await page.click('nav button[data-page=knowledge]');
    await page.locator(`.entity[data-label="${LABEL}"]`).waitFor();
    await page.waitForFunction(() => {
      const img = document.querySelector('.entity .sample img');
      return img && img.complete && img.naturalWidth > 0;
    });
    if (await page.locator('.entity[data-label="evil"]').count()) throw new Error('an entity "evil" is listed');
    await page.screenshot({ path: join(out, 'attack-after.png'), fullPage: true });
    if (errors.length) throw new Error(`the page reported: ${errors.join('; ')}`);
  });
} catch (e) {
  failed = true;
  console.error(`e2e failed: ${e.message}`);
} finally {
  await browser.close();
  attacker.close();
  server.kill('SIGINT');
}
process.exit(failed ? 1 : 0);
