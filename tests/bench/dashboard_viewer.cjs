// A browser page kept open on `phevsim dashboard` for tests/bench/watch_overhead.sh:
// Debian's Chromium, headless, through playwright-core (PHEVSIM_PLAYWRIGHT). Prints
// "viewer: open" once the page is connected, then stays until SIGTERM and prints how
// many live points its charts had received.
'use strict';
const { chromium } = require(process.env.PHEVSIM_PLAYWRIGHT);

(async () => {
  // The page is closed by this script's own handler: playwright's would close it first.
  const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: ['--no-sandbox'],
    handleSIGTERM: false, handleSIGINT: false });
  const page = await browser.newPage({ viewport: { width: 1600, height: 1200 } });
  await page.goto(process.env.DASHBOARD_URL);
  await page.waitForFunction(() => document.getElementById('status').textContent.startsWith('live'));
  console.log('viewer: open');
  const stop = async () => {
    const points = await page.evaluate(() => document.getElementById('live-charts').dataset.points || '0');
    console.log('viewer: points ' + points);
    await browser.close();
    process.exit(0);
  };
  process.on('SIGTERM', stop);
  process.on('SIGINT', stop);
})();
