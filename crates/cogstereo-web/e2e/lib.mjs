// What the end-to-end scripts share: starting `cogstereo serve`, launching Debian's Chromium
// headless, timing each step, and failing on any page error or request outside the server.
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';
import { mkdirSync, mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export const TIMEOUT = 120_000;

// The motorcycle's headlight in im0.png (741 x 500): the box the pair scripts teach.
export const HEADLIGHT = { label: 'headlight', box: [505, 118, 62, 70], width: 741 };

// `node SCRIPT BINARY DIR OUT_DIR`: the three, OUT_DIR made; the usage line and exit 2 when one
// is missing.
export function cliArgs(script, dirName) {
  const [bin, dir, out] = process.argv.slice(2);
  if (!bin || !dir || !out) {
    console.error(`usage: node ${script} BINARY ${dirName} OUT_DIR`);
    process.exit(2);
  }
  mkdirSync(out, { recursive: true });
  return [bin, dir, out];
}

// `cogstereo serve --kb (a new file) ARGS --addr 127.0.0.1:0`; resolves with the URL its first
// stderr line gives.
export function startServer(bin, args) {
  const kb = join(mkdtempSync(join(tmpdir(), 'cogstereo-e2e-')), 'kb.db');
  const server = spawn(bin, ['serve', '--kb', kb, ...args, '--addr', '127.0.0.1:0'], { stdio: ['ignore', 'inherit', 'pipe'] });
  return new Promise((resolve, reject) => {
    let err = '';
    server.stderr.on('data', (chunk) => {
      err += chunk;
      // The whole first line only: a chunk may end inside it.
      if (!err.includes('\n')) return;
      const first = err.split('\n')[0];
      const m = /^listening on (http:\/\/\S+)$/.exec(first);
      if (m) resolve({ server, url: m[1], kb });
      else reject(new Error(`unexpected first stderr line: ${first}`));
    });
    server.on('exit', (code) => reject(new Error(`server exited (${code}): ${err}`)));
  });
}

export async function step(name, f) {
  const t = Date.now();
  await f();
  console.log(`ok ${name} (${Date.now() - t} ms)`);
}

// Debian's Chromium, headless, with `extra` flags.
export function launch(extra = []) {
  return chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', ...extra],
  });
}

// Serves `args`, opens a page on it and runs `test(page, url)`; exits non-zero when a step
// throws or the page reported an error.
export async function run(bin, args, test) {
  const { server, url } = await startServer(bin, args);
  const browser = await launch();
  let failed = false;
  try {
    // The page's Content-Security-Policy forbids eval, which waitForFunction needs.
    const page = await browser.newPage({ viewport: { width: 1400, height: 1000 }, bypassCSP: true });
    page.setDefaultTimeout(TIMEOUT);
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    page.on('requestfailed', (r) => { if (!r.url().includes('/api/events')) errors.push(`request failed: ${r.url()}`); });
    page.on('request', (r) => { if (!r.url().startsWith(url)) errors.push(`request outside the server: ${r.url()}`); });
    await test(page, url);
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
}

// Drags a box `[x, y, w, h]` (image pixels) on the Teach page's canvas, of `width` pixels.
export async function drawBox(page, box, width) {
  const canvas = page.locator('#teach-canvas');
  await page.waitForFunction((w) => document.getElementById('teach-canvas').width === w, width);
  const b = await canvas.boundingBox();
  const scale = b.width / width;
  const at = (x, y) => [b.x + x * scale, b.y + y * scale];
  await page.mouse.move(...at(box[0], box[1]));
  await page.mouse.down();
  await page.mouse.move(...at(box[0] + box[2], box[1] + box[3]), { steps: 12 });
  await page.mouse.up();
  const text = await page.textContent('#teach-box');
  if (!/Box: x \d+, y \d+/.test(text)) throw new Error(`no box drawn: ${text}`);
}
