// End-to-end on a stream: `cogstereo serve` on the EuRoC folder (95 raw frames, calibrated from
// its sensor.yaml files), driven in headless Chromium. Teaches the checkerboard with one box on
// a paused frame and sees it found there and on the next frame; then plays, pauses, steps and
// seeks (forward, and back past the frames the server keeps), and on every frame shown checks
// the frame index asked for, the board's box with label, P and Z (in metres) over the left
// image against the dataset's truth (board_truth.json), the matched box over the right one, its
// point on the bird's-eye plot, and the ms per frame. Screenshots go to OUT.
//
// node e2e-stream.mjs BINARY EUROC_DIR OUT_DIR
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { cliArgs, drawBox, run, step } from './lib.mjs';

const [bin, euroc, out] = cliArgs('e2e-stream.mjs', 'EUROC_DIR');
const LABEL = 'board';
const BOX = [627, 186, 52, 69]; // the checkerboard in the first left frame (752 x 480)
const WIDTH = 752;
const FRAMES = 95;
// Per frame: the board's box and its centre (m) in the raw left camera, from OpenCV alone.
const TRUTH = JSON.parse(readFileSync(join(euroc, 'board_truth.json'), 'utf8')).frames;
// A box found is the board when it overlaps the truth's this much (intersection over union).
const MIN_IOU = 0.5;
// Z may differ from the truth's by this fraction.
const Z_TOLERANCE = 0.05;
// How long a paused player must stay on its frame.
const STILL_MS = 1500;
// Channel difference allowed between a drawn pixel and the track's colour (antialiasing).
const COLOUR_SLACK = 40;

function iou(a, b) {
  const w = Math.min(a[0] + a[2], b[0] + b[2]) - Math.max(a[0], b[0]);
  const h = Math.min(a[1] + a[3], b[1] + b[3]) - Math.max(a[1], b[1]);
  const inter = Math.max(0, w) * Math.max(0, h);
  return inter / (a[2] * a[3] + b[2] * b[3] - inter);
}

const shownFrame = async (page) => Number(/^frame (\d+) of/.exec(await page.textContent('#frame-label'))[1]) - 1;

// Waits for the Live page to show frame `i` (from 0), then checks everything it must show.
async function checkShown(page, i) {
  await page.waitForFunction(([n, total]) => document.getElementById('frame-label').textContent.startsWith(`frame ${n} of ${total}`), [i + 1, FRAMES]);
  const row = page.locator(`#live-table tr[data-label="${LABEL}"]`);
  if (await row.count() !== 1) throw new Error(`frame ${i}: the board is not listed once`);
  const rect = (await row.getAttribute('data-rect')).split(',').map(Number);
  const match = (await row.getAttribute('data-match')).split(',').map(Number);
  const track = Number(await row.getAttribute('data-track'));
  const truth = TRUTH[i];
  const overlap = iou(rect, truth.bbox);
  if (overlap < MIN_IOU) throw new Error(`frame ${i}: box ${rect} is not the board ${truth.bbox} (IoU ${overlap.toFixed(2)})`);
  if (match.length !== 4) throw new Error(`frame ${i}: the board is not matched in the right image`);
  const z = Number(/^([\d.]+) m$/.exec(await row.locator('td').nth(3).textContent())[1]);
  if (Math.abs(z - truth.centre_m[2]) > Z_TOLERANCE * truth.centre_m[2]) throw new Error(`frame ${i}: Z ${z} m, the truth ${truth.centre_m[2]} m`);
  const left = await page.getAttribute('#left', 'aria-label');
  if (!new RegExp(`#${track} ${LABEL} P=[\\d.]+ Z=[\\d.]+ m`).test(left)) throw new Error(`frame ${i}: the left image shows ${left}`);
  const right = await page.getAttribute('#right', 'aria-label');
  if (!right.includes(`#${track} ${LABEL}`)) throw new Error(`frame ${i}: the right image shows ${right}`);
  const above = await page.getAttribute('#birdseye', 'aria-label');
  const at = new RegExp(`#${track} ${LABEL} X=[-\\d.]+ m Z=[\\d.]+ m at (\\d+),(\\d+)`).exec(above);
  if (!at) throw new Error(`frame ${i}: the bird's-eye plot shows ${above}`);
  // The boxes and the point are drawn in the track's colour where they say.
  const drawn = await page.evaluate(([t, r, m, p]) => {
    const px = (id, x, y) => Array.from(document.getElementById(id).getContext('2d').getImageData(x, y, 1, 1).data.slice(0, 3));
    const hex = colour(t);
    const want = [1, 3, 5].map((k) => parseInt(hex.slice(k, k + 2), 16));
    return { want, left: px('left', r[0], r[1] + (r[3] >> 1)), right: px('right', m[0], m[1] + (m[3] >> 1)), above: px('birdseye', p[0], p[1]) };
  }, [track, rect, match, [Number(at[1]), Number(at[2])]]);
  for (const where of ['left', 'right', 'above']) {
    if (drawn[where].some((v, k) => Math.abs(v - drawn.want[k]) > COLOUR_SLACK)) {
      throw new Error(`frame ${i}: ${where}: pixel ${drawn[where]} is not the track's colour ${drawn.want}`);
    }
  }
  const ms = await page.textContent('#ms');
  if (!/^\d+ ms per frame$/.test(ms)) throw new Error(`frame ${i}: "${ms}"`);
  console.log(`  frame ${i}: box ${rect} (IoU ${overlap.toFixed(2)} with the truth), matched ${match}, Z ${z} m (truth ${truth.centre_m[2]}), ${ms}`);
}

async function seek(page, i) {
  await page.locator('#seek').fill(String(i));
  await checkShown(page, i);
}

await run(bin, [euroc], async (page, url) => {
  await step('open the page on the EuRoC stream', async () => {
    await page.goto(url);
    await page.waitForFunction((n) => document.getElementById('status').textContent.startsWith(`EuRoC/ASL: ${n} frame(s) · distances in m`), FRAMES);
    await page.waitForFunction((w) => document.getElementById('left').width === w, WIDTH);
    await page.waitForFunction((n) => document.getElementById('frame-label').textContent.startsWith(`frame 1 of ${n}`), FRAMES);
  });

  await step('teach the board with one box on a paused frame; it is found there', async () => {
    await page.click('nav button[data-page=teach]');
    await page.click('#teach-next');
    await page.click('#teach-next');
    await page.waitForFunction(() => document.getElementById('teach-frame').textContent.startsWith('frame 3 of'));
    await drawBox(page, BOX, WIDTH);
    await page.fill('#label', LABEL);
    await page.click('#learn');
    await page.waitForFunction(() => document.getElementById('teach-message').textContent.startsWith('Learnt'));
    await page.waitForSelector(`#teach-table tr[data-label="${LABEL}"]`);
    await page.screenshot({ path: join(out, 'stream-teach.png') });
  });

  await step('step: the board is found on the next frame', async () => {
    await page.click('#teach-next');
    await page.waitForFunction(() => document.getElementById('teach-frame').textContent.startsWith('frame 4 of'));
    await page.waitForSelector(`#teach-table tr[data-label="${LABEL}"]`);
    await page.click('nav button[data-page=live]');
    await checkShown(page, 3);
  });

  let paused;
  await step('play, then pause: the frames advance, then stay', async () => {
    const from = await shownFrame(page);
    await page.click('#play');
    await page.waitForFunction((f) => /^frame (\d+)/.exec(document.getElementById('frame-label').textContent)[1] - 1 >= f + 5, from);
    await page.screenshot({ path: join(out, 'stream-playing.png') });
    await page.click('#play');
    await page.waitForFunction(() => document.getElementById('play').textContent.includes('Play'));
    // The page shows the frame the player stopped on.
    await page.waitForTimeout(STILL_MS);
    paused = await shownFrame(page);
    const player = await (await page.request.get(`${url}/api/player`)).json();
    if (player.playing || player.frame !== paused) throw new Error(`paused on ${paused}, the player is at ${JSON.stringify(player)}`);
    await page.waitForTimeout(STILL_MS);
    if (await shownFrame(page) !== paused) throw new Error('the frames went on after pause');
    await checkShown(page, paused);
  });

  await step('step forward one frame', async () => {
    await page.click('#step');
    await checkShown(page, paused + 1);
  });

  await step('seek to a later frame, then back to an earlier one', async () => {
    await seek(page, 80);
    await page.screenshot({ path: join(out, 'stream-seek.png') });
    await seek(page, 5);
    await seek(page, 94);
    await page.screenshot({ path: join(out, 'stream-last.png') });
  });
});
