// report.html in a real headless browser (Debian's chromium through playwright-core), opened straight from disk:
//   node tests/browser/report.test.mjs AUDIT_DIR/report.html OUT_DIR
// Fails (exit 1) unless the page loads with no console error, page error, failed request or network request, every
// image decodes, the number keys and buttons switch the shown image (and its pixels), Shift+digit picks the image
// right of the split, the slider and the arrow keys move the split, the wheel zooms and a drag pans both panes
// together, exposure brightens the image, M toggles the error map, and table rows select their run. Saves
// OUT_DIR/report.png (the page) and OUT_DIR/viewer.png (the first viewer). CHROMIUM overrides /usr/bin/chromium.
import { inChromium } from './chromium.mjs';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [htmlArg, outArg] = process.argv.slice(2);
if (!htmlArg || !outArg) {
  console.error('usage: node report.test.mjs REPORT_HTML OUT_DIR');
  process.exit(2);
}
const html = path.resolve(htmlArg);
const out = path.resolve(outArg);
fs.mkdirSync(out, { recursive: true });
const report = JSON.parse(fs.readFileSync(path.join(path.dirname(html), 'report.json'), 'utf8'));
const SLOTS = ['reference', 'pt', 'pt+oidn', 'ic', 'ic+oidn', 'diff', 'flip'];
await inChromium('report.test.mjs', 120, { viewport: { width: 1400, height: 1000 } }, run);

async function run(context) {
  const page = context.pages()[0] || (await context.newPage());
  const problems = [];
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} (${r.failure() && r.failure().errorText})`));
  page.on('request', (r) => { if (!/^(file|data):/.test(r.url())) problems.push(`network request: ${r.url()}`); });
  await page.goto(pathToFileURL(html).href, { waitUntil: 'load' });

  // every image decodes
  const imgs = await page.evaluate(async () => {
    const all = [...document.images].filter((i) => i.getAttribute('src'));
    // decode() rejects a broken or truncated file (a truncated PNG still has its size)
    const failed = await Promise.all(all.map((i) => i.decode().then(() => null, (e) => `${i.getAttribute('src')}: ${e.name}`)));
    const bad = failed.filter(Boolean).concat(all.filter((i) => !(i.complete && i.naturalWidth > 0)).map((i) => `${i.getAttribute('src')}: no size`));
    return { n: all.length, bad, preload: document.querySelectorAll('.preload img').length };
  });
  assert.deepEqual(imgs.bad, [], 'images that did not decode');
  const expected = report.scenes.reduce((n, s) => n + 1 + 3 * s.runs.length, 0);
  assert.equal(imgs.preload, expected, 'the page lists the reference and every run\'s image, ×16 difference and FLIP map');
  assert.ok(imgs.n > expected, 'the charts and viewers show images too');

  const data = await page.evaluate(() => JSON.parse(document.getElementById('audit-data').textContent));
  const sc = data.scenes[0];
  const V = '.viewer[data-scene="0"]';
  const viewer = page.locator(V);
  const main = page.locator(`${V} .pane.main`);
  const mapPane = page.locator(`${V} .pane.map`);
  const state = () => page.evaluate((sel) => {
    const v = document.querySelector(sel);
    const q = (s) => v.querySelector(s);
    return {
      ...v.dataset,
      active: v.classList.contains('active'),
      srcA: q('.layer.a img').getAttribute('src'),
      srcB: q('.layer.b img').getAttribute('src'),
      srcM: q('.layer.m img').getAttribute('src'),
      decodedA: q('.layer.a img').naturalWidth > 0,
      clipB: getComputedStyle(q('.layer.b')).clipPath,
      filterA: getComputedStyle(q('.layer.a')).filter,
      tMain: q('.pane.main .stage').style.transform,
      tMap: q('.pane.map .stage').style.transform,
      splitX: q('.splitline').getBoundingClientRect().left - q('.pane.main').getBoundingClientRect().left,
      paneW: q('.pane.main').getBoundingClientRect().width,
    };
  }, V);
  const shot = () => main.screenshot();
  // mean luminance of a screenshot, decoded in a blank page (a data: image does not taint the canvas)
  const probe = await context.newPage();
  const luma = (buf) => probe.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let s = 0;
    for (let i = 0; i < d.length; i += 4) s += 0.2126 * d[i] + 0.7152 * d[i + 1] + 0.0722 * d[i + 2];
    return s / (d.length / 4);
  }, buf.toString('base64'));
  await page.bringToFront(); // a background tab gets its animation frames throttled

  let s = await state();
  assert.equal(s.a, 'ic', 'the viewer opens on IC');
  assert.equal(s.b, 'reference', 'with the reference right of the split');
  assert.ok(s.active, 'the first viewer takes the keys');
  await main.hover();

  // the number keys: each slot shows its equal-time image
  const expect = (slot) => {
    const run = (m) => sc.runs[sc.equalTime[m]];
    if (slot === 'reference') return sc.reference;
    if (slot === 'diff') return run('ic').diff;
    if (slot === 'flip') return run('ic').flipMap;
    return run(slot).img;
  };
  // split fully right: the left image fills the pane
  await page.locator(`${V} input.split`).fill('100');
  const shots = {};
  for (const [i, slot] of SLOTS.entries()) {
    if (slot === 'diff' || slot === 'flip') await page.keyboard.press('4'); // maps of IC
    await page.keyboard.press(String(i + 1));
    s = await state();
    assert.equal(s.a, slot, `key ${i + 1}`);
    assert.equal(s.srcA, expect(slot), `key ${i + 1} shows ${slot}`);
    assert.ok(s.decodedA, `${slot} decoded`);
    shots[slot] = await shot();
  }
  for (const [x, y] of [['reference', 'pt'], ['pt', 'pt+oidn'], ['pt', 'ic'], ['ic', 'ic+oidn'], ['ic', 'diff'], ['diff', 'flip']]) {
    assert.ok(!shots[x].equals(shots[y]), `the pane's pixels change between ${x} and ${y}`);
  }
  // buttons do the same
  await page.locator(`${V} button.img[data-slot="pt"]`).click();
  assert.equal((await state()).a, 'pt', 'the PT button');

  // the split: Shift+digit picks the right image, the slider and the arrows move the line
  await main.hover();
  await page.keyboard.press('Shift+Digit1');
  s = await state();
  assert.equal(s.b, 'reference');
  assert.equal(s.split, '0.5000', 'picking a right image opens the split');
  const before = await shot();
  await page.locator(`${V} input.split`).fill('20');
  s = await state();
  assert.equal(s.split, '0.2000');
  assert.match(s.clipB, /inset\(0px 0px 0px 20%\)/, 'the right image is clipped at the split');
  assert.ok(Math.abs(s.splitX - 0.2 * s.paneW) < 3, `split line at 20 % of the pane (${s.splitX} of ${s.paneW})`);
  assert.ok(!before.equals(await shot()), 'moving the split changes the pixels');
  await main.click(); // focus off the slider (a focused slider takes the arrows itself)
  await page.keyboard.press('ArrowRight');
  assert.equal((await state()).split, '0.2200', 'ArrowRight moves the split');

  // exposure: brighter by a stop
  await page.keyboard.press('2');
  await page.locator(`${V} input.split`).fill('100');
  await main.hover();
  const dark = await luma(await shot());
  await page.keyboard.press(']');
  await page.keyboard.press(']');
  s = await state();
  assert.equal(s.ev, '1');
  assert.match(s.filterA, /url\(/, 'the exposure filter is on');
  const bright = await luma(await shot());
  assert.ok(bright > dark * 1.2, `+1 EV brightens (mean ${dark.toFixed(1)} -> ${bright.toFixed(1)})`);
  await page.keyboard.press('e');
  assert.equal((await state()).ev, '0');

  // zoom and pan, both panes together
  const t0 = (await state()).tMain;
  const box = await main.boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.wheel(0, -600);
  await page.waitForFunction(([sel, t]) => document.querySelector(`${sel} .pane.main .stage`).style.transform !== t, [V, t0]);
  s = await state();
  assert.notEqual(s.tMain, t0, 'the wheel zooms');
  assert.equal(s.tMap, s.tMain, 'the error-map pane zooms with it');
  const z = Number(s.zoom);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 40, box.y + box.height / 2 + 25, { steps: 4 });
  await page.mouse.up();
  const s2 = await state();
  assert.notEqual(s2.tMain, s.tMain, 'a drag pans');
  assert.equal(s2.tMap, s2.tMain, 'the error-map pane pans with it');
  assert.equal(Number(s2.zoom), z, 'panning keeps the zoom');
  // a drag on the map pane moves the main pane
  const mb = await mapPane.boundingBox();
  await page.mouse.move(mb.x + 30, mb.y + 30);
  await page.mouse.down();
  await page.mouse.move(mb.x + 10, mb.y + 20, { steps: 3 });
  await page.mouse.up();
  const s3 = await state();
  assert.notEqual(s3.tMain, s2.tMain, 'dragging the map pane pans the main pane');
  assert.equal(s3.tMap, s3.tMain);
  await page.keyboard.press('0');
  assert.equal((await state()).tMain, t0, '0 fits again');

  // the right pane's error map
  const m0 = (await state()).map;
  await page.keyboard.press('m');
  s = await state();
  assert.notEqual(s.map, m0, 'M toggles the error map');
  assert.ok(s.srcM.endsWith(s.map === 'flip' ? '-flip.png' : '-diff16.png'), s.srcM);

  // table rows show their run
  const j = sc.runs.findIndex((r, k) => r.method === 'pt' && k !== sc.equalTime.pt && r.img);
  assert.ok(j >= 0, 'the fixture audit has a second PT run');
  await page.locator(`#run-${sc.slug}-${j} td:nth-child(3)`).click();
  s = await state();
  assert.equal(s.a, 'pt');
  assert.equal(s.srcA, sc.runs[j].img, 'a row click shows that run');
  assert.ok(await page.locator(`#run-${sc.slug}-${j}`).evaluate((tr) => tr.classList.contains('shown')), 'and marks its row');
  // Table 2's row: the scene's best IC run
  await page.locator('#table2 tbody tr').first().locator('a').click();
  await page.waitForFunction((sel) => document.querySelector(sel).dataset.a === 'ic', V);
  assert.equal((await state()).srcA, sc.runs[sc.equalTime.ic].img, 'Table 2 links to the best IC run');

  // a picture for people: the split at 50 %, IC left, reference right
  await page.keyboard.press('4');
  await page.keyboard.press('Shift+Digit1');
  await viewer.screenshot({ path: path.join(out, 'viewer.png') });
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: path.join(out, 'report.png'), fullPage: true });
  await probe.close();
  assert.deepEqual(problems, [], 'console errors, page errors or requests');
}
