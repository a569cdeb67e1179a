// End-to-end: `cogstereo serve` on a stereo pair, driven in headless Chromium. Opens the page,
// draws a box on the canvas with the mouse, learns it, sees the detection appear, inspects it,
// checks the Knowledge page, marks a counter-example and undoes it. Screenshots go to OUT.
//
// node e2e.mjs BINARY PAIR_DIR OUT_DIR
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const [bin, pair, out] = process.argv.slice(2);
if (!bin || !pair || !out) { console.error('usage: node e2e.mjs BINARY PAIR_DIR OUT_DIR'); process.exit(2); }
mkdirSync(out, { recursive: true });
const LABEL = 'headlight';
const BOX = [505, 118, 62, 70]; // the motorcycle's headlight in im0.png (741 x 500)
const TIMEOUT = 120_000;

function startServer() {
  const kb = join(mkdtempSync(join(tmpdir(), 'cogstereo-e2e-')), 'kb.db');
  const server = spawn(bin, ['serve', '--kb', kb, pair, '--addr', '127.0.0.1:0'], { stdio: ['ignore', 'inherit', 'pipe'] });
  return new Promise((resolve, reject) => {
    let err = '';
    server.stderr.on('data', (chunk) => {
      err += chunk;
      // The whole first line only: a chunk may end inside it.
      if (!err.includes('\n')) return;
      const first = err.split('\n')[0];
      const m = /^listening on (http:\/\/\S+)$/.exec(first);
      if (m) resolve({ server, url: m[1] });
      else reject(new Error(`unexpected first stderr line: ${first}`));
    });
    server.on('exit', (code) => reject(new Error(`server exited (${code}): ${err}`)));
  });
}

async function step(name, f) {
  const t = Date.now();
  await f();
  console.log(`ok ${name} (${Date.now() - t} ms)`);
}

const { server, url } = await startServer();
const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--no-first-run'],
});
let failed = false;
try {
  // The page's Content-Security-Policy forbids eval, which waitForFunction needs.
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 }, bypassCSP: true });
  page.setDefaultTimeout(TIMEOUT);
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('requestfailed', (r) => { if (!r.url().includes('/api/events')) errors.push(`request failed: ${r.url()}`); });
  page.on('request', (r) => { if (!r.url().startsWith(url)) errors.push(`request outside the server: ${r.url()}`); });

  await step('open the page on a served pair', async () => {
    await page.goto(url);
    await page.waitForFunction(() => document.getElementById('status').textContent.includes('stereo pair'));
    await page.waitForFunction(() => document.getElementById('left').width === 741);
    await page.screenshot({ path: join(out, 'live-before.png') });
  });

  await step('draw a box on the canvas with the mouse', async () => {
    await page.click('nav button[data-page=teach]');
    const canvas = page.locator('#teach-canvas');
    await page.waitForFunction(() => document.getElementById('teach-canvas').width === 741);
    const b = await canvas.boundingBox();
    const scale = b.width / 741;
    const at = (x, y) => [b.x + x * scale, b.y + y * scale];
    await page.mouse.move(...at(BOX[0], BOX[1]));
    await page.mouse.down();
    await page.mouse.move(...at(BOX[0] + BOX[2], BOX[1] + BOX[3]), { steps: 12 });
    await page.mouse.up();
    const text = await page.textContent('#teach-box');
    if (!/Box: x \d+, y \d+/.test(text)) throw new Error(`no box drawn: ${text}`);
    await page.fill('#label', LABEL);
  });

  await step('learn it and see the detection appear', async () => {
    await page.click('#learn');
    await page.waitForFunction(() => document.getElementById('teach-message').textContent.startsWith('Learnt'));
    await page.waitForSelector(`#teach-table tr[data-label="${LABEL}"]`);
    await page.screenshot({ path: join(out, 'teach.png') });
    await page.click('nav button[data-page=live]');
    await page.waitForSelector(`#live-table tr[data-label="${LABEL}"]`);
    await page.screenshot({ path: join(out, 'live.png') });
  });

  await step('inspect the detection', async () => {
    await page.click(`#live-table tr[data-label="${LABEL}"] button`);
    await page.waitForFunction(() => document.getElementById('inspect-message').textContent.startsWith('Detection'));
    const rows = await page.locator('#numbers tbody tr').count();
    if (rows < 5) throw new Error(`only ${rows} numbers shown`);
    await page.screenshot({ path: join(out, 'inspect.png'), fullPage: true });
  });

  await step('check the Knowledge page', async () => {
    await page.click('nav button[data-page=knowledge]');
    const card = page.locator(`.entity[data-label="${LABEL}"]`);
    await card.waitFor();
    await page.waitForFunction(() => {
      const img = document.querySelector('.entity .sample img');
      return img && img.complete && img.naturalWidth > 0;
    });
    const sessions = await card.locator('.session').count();
    if (sessions < 1) throw new Error('no session listed');
    await page.screenshot({ path: join(out, 'knowledge.png'), fullPage: true });
  });

  await step('mark a counter-example, then undo it', async () => {
    await page.click('nav button[data-page=teach]');
    await page.click(`#teach-table tr[data-label="${LABEL}"] button:has-text("Not this")`);
    await page.waitForFunction(() => document.getElementById('teach-message').textContent.includes('is not'));
    await page.click('#undo');
    await page.waitForFunction(() => document.getElementById('teach-message').textContent.startsWith('Undid'));
  });

  if (errors.length) throw new Error(`the page reported: ${errors.join('; ')}`);
} catch (e) {
  failed = true;
  console.error(`e2e failed: ${e.message}`);
  for (const p of browser.contexts().flatMap((c) => c.pages())) {
    console.error(`at ${p.url()}: ${(await p.content().catch(() => '')).slice(0, 300)}`);
  }
} finally {
  await browser.close();
  server.kill('SIGINT');
}
process.exit(failed ? 1 : 0);
