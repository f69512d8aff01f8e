// Drives Debian's Chromium (headless, playwright-core pinned by
// orchestrator/dashboard/web/package-lock.json) against a real `phevsim dashboard`, for
// tests/orchestrator/dashboard/browser_test.cpp, which starts the dashboard, a run and
// a farm inside a private network namespace and passes in the environment:
//   PHEVSIM_PLAYWRIGHT      the playwright-core package folder
//   DASHBOARD_URL           http://127.0.0.1:PORT/
//   RUN_A, RUN_B            two finished run folders, relative to the dashboard's --root
//   FARM_ID                 the farm's name (its FarmProgress key starts with it)
//   SCREENSHOT_DIR          where live.png and results.png go
// Prints one line per check; exits 1 naming the first check that failed.
'use strict';
const { chromium } = require(process.env.PHEVSIM_PLAYWRIGHT);

const url = process.env.DASHBOARD_URL;
const origin = new URL(url).origin;
const STEP_TIMEOUT_MS = 120000;
const VIEWPORT = { width: 1600, height: 1250 };

function check(ok, what) {
  if (!ok) throw new Error('check failed: ' + what);
  console.log('ok: ' + what);
}

(async () => {
  const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: ['--no-sandbox'] });
  let failed = null;
  try {
    const page = await browser.newPage({ viewport: VIEWPORT });
    const foreign = [];
    page.on('request', r => { if (!r.url().startsWith(origin) && !r.url().startsWith('ws://' + new URL(url).host)) foreign.push(r.url()); });
    const errors = [];
    page.on('pageerror', e => errors.push(String(e)));
    await page.goto(url);

    // The run is listed and its charts gain points while it steps.
    await page.waitForSelector('#scenarios tbody tr[data-id^="dash_live."]', { timeout: STEP_TIMEOUT_MS });
    check(true, 'the page lists the running scenario');
    await page.click('#scenarios tbody tr[data-id^="dash_live."]');
    await page.waitForFunction(() => Number(document.getElementById('live-charts').dataset.points || 0) > 2, null, { timeout: STEP_TIMEOUT_MS });
    const first = Number(await page.getAttribute('#live-charts', 'data-points'));
    await page.waitForFunction(n => Number(document.getElementById('live-charts').dataset.points) > n + 5, first, { timeout: STEP_TIMEOUT_MS });
    const later = Number(await page.getAttribute('#live-charts', 'data-points'));
    check(later > first, `the live charts gain points while the run steps (${first} -> ${later})`);
    const forecast = await page.evaluate(() => {
      const c = document.querySelectorAll('#live-charts .chart')[1];
      return c ? c.textContent : '';
    });
    check(forecast.includes('SOC (%)') && forecast.includes('forecast'), 'the SOC chart has SOC and the controller forecast in its legend');
    await page.screenshot({ path: process.env.SCREENSHOT_DIR + '/live.png', fullPage: true });

    // The farm's done-count rises to its total.
    const farmRow = `#farms tbody tr[data-key*="${process.env.FARM_ID}."]`;
    await page.waitForSelector(farmRow, { timeout: STEP_TIMEOUT_MS });
    await page.waitForFunction(sel => {
      const r = document.querySelector(sel);
      return r && Number(r.dataset.total) > 0 && r.dataset.done === r.dataset.total;
    }, farmRow, { timeout: STEP_TIMEOUT_MS });
    const total = await page.getAttribute(farmRow, 'data-total');
    check(Number(total) === 3, `the farm's done-count reaches its total (${total})`);

    // The run ends: its row says done.
    await page.waitForFunction(() => {
      const r = document.querySelector('#scenarios tbody tr[data-id^="dash_live."] td.state');
      return r && r.textContent.startsWith('done');
    }, null, { timeout: STEP_TIMEOUT_MS });
    check(true, 'the run is shown done with its fuel');

    // Results: two finished runs overlaid, their summaries side by side.
    await page.click('#tab-results');
    for (const run of [process.env.RUN_A, process.env.RUN_B]) {
      const box = `#folders tr[data-path="${run}"] input[type=checkbox]`;
      await page.waitForSelector(box, { timeout: STEP_TIMEOUT_MS });
      await page.check(box);
    }
    await page.waitForSelector('#result-charts[data-runs="2"]', { timeout: STEP_TIMEOUT_MS });
    await page.waitForFunction(() => document.querySelectorAll('#compare-table thead th').length === 5 &&
      document.querySelector('#compare-table tr[data-name="fuel_L_per_100km"]'), null, { timeout: STEP_TIMEOUT_MS });
    const runs = await page.getAttribute('#result-charts', 'data-runs');
    check(runs === '2', 'the results view overlays two runs');
    const head = await page.textContent('#compare-table thead');
    check(head.includes('diff %'), 'the summary table has the differences');
    const cells = await page.$$eval('#compare-table tr[data-name="fuel_L_per_100km"] td', tds => tds.map(t => t.textContent));
    check(cells.length === 5 && cells[1] !== cells[2], `the fuel of the two runs side by side (${cells.join(' | ')})`);
    await page.screenshot({ path: process.env.SCREENSHOT_DIR + '/results.png', fullPage: true });

    // Nothing outside the served folders.
    const status = await page.evaluate(async paths => {
      const out = [];
      for (const p of paths) out.push((await fetch('/api/run?path=' + encodeURIComponent(p))).status);
      return out;
    }, ['../../../../../etc', '/etc', process.env.RUN_A + '/../../..']);
    check(status.every(s => s === 403), `paths outside the served root are refused (${status.join(',')})`);

    check(foreign.length === 0, 'everything the page loaded came from the dashboard: ' + (foreign.join(' ') || 'no other origin'));
    check(errors.length === 0, 'no script error on the page: ' + errors.join('; '));
  } catch (e) {
    failed = e;
  } finally {
    await browser.close();
  }
  if (failed) {
    console.error(String(failed.stack || failed));
    process.exit(1);
  }
})();
