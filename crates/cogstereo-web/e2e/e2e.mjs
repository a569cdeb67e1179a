// End-to-end: `cogstereo serve` on a stereo pair, driven in headless Chromium. Opens the page,
// draws a box on the canvas with the mouse, learns it, sees the detection appear, inspects it,
// checks the Knowledge page, marks a counter-example and undoes it. Screenshots go to OUT.
//
// node e2e.mjs BINARY PAIR_DIR OUT_DIR
import { join } from 'node:path';
import { cliArgs, drawBox, HEADLIGHT, run, step } from './lib.mjs';

const [bin, pair, out] = cliArgs('e2e.mjs', 'PAIR_DIR');
const { label: LABEL, box: BOX, width: WIDTH } = HEADLIGHT;

await run(bin, [pair], async (page, url) => {
  await step('open the page on a served pair', async () => {
    await page.goto(url);
    await page.waitForFunction(() => document.getElementById('status').textContent.includes('stereo pair'));
    await page.waitForFunction((w) => document.getElementById('left').width === w, WIDTH);
    await page.screenshot({ path: join(out, 'live-before.png') });
  });

  await step('draw a box on the canvas with the mouse', async () => {
    await page.click('nav button[data-page=teach]');
    await drawBox(page, BOX, WIDTH);
    await page.fill('#label', LABEL);
  });

  await step('learn it and see the detection appear', async () => {
    await page.click('#learn');
    await page.waitForFunction(() => document.getElementById('teach-message').textContent.startsWith('Learnt'));
    await page.waitForSelector(`#teach-table tr[data-label="${LABEL}"]`);
    await page.screenshot({ path: join(out, 'teach.png') });
    await page.click('nav button[data-page=live]');
    await page.waitForSelector(`#live-table tr[data-label="${LABEL}"]`);
    // Middlebury's calib.txt is in millimetres: Z says so on the image and in the header.
    const left = await page.getAttribute('#left', 'aria-label');
    if (!new RegExp(`${LABEL} P=[\\d.]+ Z=\\d+ mm`).test(left)) throw new Error(`the left image shows ${left}`);
    if (!(await page.textContent('#status')).includes('distances in mm')) throw new Error('no unit in the header');
    await page.screenshot({ path: join(out, 'live.png'), fullPage: true });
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
});
