// A report.html rebuilt from a hostile report.json, in a real headless browser: fails (exit 1) if any script the
// values tried to inject runs (an inline handler or a <script> setting window.__pwned, or an alert/confirm dialog),
// or if the page's own script did not run (the Content-Security-Policy must let exactly that one through).
//   node tests/browser/hostile.test.mjs REPORT_HTML
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { inChromium } from './chromium.mjs';

const html = path.resolve(process.argv[2] || '');
await inChromium('hostile.test.mjs', 60, {}, async (context) => {
  const page = context.pages()[0] || (await context.newPage());
  const dialogs = [];
  page.on('dialog', async (d) => { dialogs.push(d.message()); await d.dismiss(); });
  await page.goto(pathToFileURL(html).href, { waitUntil: 'load' });
  await page.waitForTimeout(500);
  const pwned = await page.evaluate(() => (window.__pwned === undefined ? null : String(window.__pwned)));
  // the page's own script sets up every image viewer (viewer.js writes its state into the viewer's data-*)
  const own = await page.evaluate(() => document.querySelectorAll('.viewer[data-a]').length);
  if (pwned !== null) throw new Error(`an injected script ran: window.__pwned = ${pwned}`);
  if (dialogs.length) throw new Error(`an injected script opened a dialog: ${dialogs.join(', ')}`);
  if (own === 0) throw new Error("no viewer was set up: the page's own script did not run");
  return `no injected script ran; the page's own script set up ${own} viewer(s)`;
});
