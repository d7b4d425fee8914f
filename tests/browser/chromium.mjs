// Debian's chromium through playwright-core for the report.html tests: a fresh profile, flags that work offline,
// and a watchdog. `inChromium(name, seconds, options, body)` runs `body(context)` and ends the process: 0 when it
// resolves (printing "name: ok" and what it returned), 1 when it throws or the watchdog fires. CHROMIUM overrides
// /usr/bin/chromium.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

export async function inChromium(name, seconds, options, body) {
  const watchdog = setTimeout(() => {
    console.error(`${name}: timed out after ${seconds} s`);
    process.exit(1);
  }, seconds * 1000);
  // this machine's network may be closed: without these flags chromium waits on connections it will never get
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'irrcache-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    ...options,
  });
  let failed = false;
  try {
    const said = await body(context);
    console.log(`${name}: ok${said ? ` (${said})` : ''}`);
  } catch (e) {
    failed = true;
    console.error(`${name}: FAILED: ${e && e.stack ? e.stack : e}`);
  } finally {
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
    clearTimeout(watchdog);
  }
  process.exit(failed ? 1 : 0);
}
