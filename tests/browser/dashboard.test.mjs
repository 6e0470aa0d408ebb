// The web dashboard in a real headless Chromium (Debian's /usr/bin/chromium via playwright-core) against
// a real meniscusd started here with a token: the page asks for the token, lists jobs and follows their
// state live, submits a tiny job whose progress bar advances while chart points arrive, shows a bad
// spec's validation error at the right line, and cancels a running job. Screenshots (desktop and 390 px)
// are kept in $MSC_BUILD_DIR/artifacts/browser/. Exits 77 (skipped) without chromium or node_modules.
//
//   MSC_BUILD_DIR=build node tests/browser/dashboard.test.mjs
//   MSC_DASHBOARD_URL=http://127.0.0.1:8470 MSC_DASHBOARD_TOKEN=… node …   (an already running server)
import { spawn } from 'node:child_process';
import { createHash } from 'node:crypto';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const src = process.env.MSC_SOURCE_DIR || path.resolve(here, '../..');
const build = process.env.MSC_BUILD_DIR || path.join(src, 'build');
const chromiumPath = process.env.MSC_CHROMIUM || '/usr/bin/chromium';
const artifacts = path.join(build, 'artifacts', 'browser');

function skip(why) {
  console.log(`SKIP: ${why}`);
  process.exit(77);
}
if (!fs.existsSync(chromiumPath)) skip(`no chromium at ${chromiumPath} (apt-get install chromium)`);
let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch {
  skip(`no playwright-core in ${here}/node_modules (cd tests/browser && npm install)`);
}

const tiny = JSON.parse(fs.readFileSync(path.join(src, 'tests/server/specs/tiny.json'), 'utf8'));
// tiny.json with a plain run of N steps in front: a few seconds (progress visible), or until cancelled
const leadingRun = (steps, name) => ({ ...tiny, name, protocol: [{ stage: 'run', steps }, ...tiny.protocol] });
const medium = leadingRun(800, 'browser-medium');
// a fixed run this long at R < 10 cells is refused with the standard interface force (docs/stability.md Owed 14)
const slow = { ...leadingRun(100000000, 'browser-slow'), numerics: { ...(tiny.numerics || {}), interface_force: 'link' } };

// ---- the daemon ---------------------------------------------------------------------------------

const freePort = () => new Promise((resolve, reject) => {
  const s = net.createServer();
  s.once('error', reject);
  s.listen(0, '127.0.0.1', () => { const { port } = s.address(); s.close(() => resolve(port)); });
});
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function startDaemon() {
  if (process.env.MSC_DASHBOARD_URL) {
    return { url: process.env.MSC_DASHBOARD_URL.replace(/\/$/, ''), token: process.env.MSC_DASHBOARD_TOKEN || '', stop() {}, log: () => '' };
  }
  const bin = path.join(build, 'meniscusd');
  if (!fs.existsSync(bin)) throw new Error(`meniscusd is not built: ${bin}`);
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'msc-browser-'));
  const token = 'browser-test-token';
  fs.writeFileSync(path.join(tmp, 'tokens'), `tester ${createHash('sha256').update(token).digest('hex')} admin\n`);
  fs.mkdirSync(path.join(tmp, 'data'));
  const port = await freePort();
  const url = `http://127.0.0.1:${port}`;
  let log = '';
  const proc = spawn(bin, ['--listen', `127.0.0.1:${port}`, '--data-dir', path.join(tmp, 'data'), '--cpu-workers', '1', '--gpus', 'none', '--omp-threads', '1',
    '--tokens', path.join(tmp, 'tokens')], { env: { ...process.env, OMP_NUM_THREADS: '1' }, stdio: ['ignore', 'pipe', 'pipe'] });
  proc.stdout.on('data', (d) => { log += d; });
  proc.stderr.on('data', (d) => { log += d; });
  const stop = () => {
    if (proc.exitCode === null) proc.kill('SIGTERM');
    fs.rmSync(tmp, { recursive: true, force: true });
  };
  for (let i = 0; i < 200; i++) {
    if (proc.exitCode !== null) throw new Error(`meniscusd exited ${proc.exitCode}:\n${log}`);
    try { if ((await fetch(`${url}/healthz`)).ok) return { url, token, stop, log: () => log.slice(-4000) }; } catch { /* not yet */ }
    await sleep(100);
  }
  stop();
  throw new Error(`meniscusd did not answer /healthz:\n${log}`);
}

// ---- the test -----------------------------------------------------------------------------------

const daemon = await startDaemon();
const api = async (method, p, body) => {
  const res = await fetch(daemon.url + p, {
    method,
    headers: { Authorization: `Bearer ${daemon.token}`, 'Content-Type': 'application/json', Accept: 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  if (!res.ok) throw new Error(`${method} ${p}: HTTP ${res.status} ${await res.text()}`);
  return res.json();
};

fs.mkdirSync(artifacts, { recursive: true });
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'msc-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: chromiumPath,
  headless: true,
  acceptDownloads: true,
  viewport: { width: 1280, height: 900 },
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync'],
});
const page = context.pages()[0] || await context.newPage();
const pageErrors = [];
page.on('pageerror', (e) => pageErrors.push(e.message));
page.on('console', (m) => { if (m.type() === 'error') console.log(`  console: ${m.text()}`); });

let step = '';
const results = [];
async function run(name, fn) {
  step = name;
  const t0 = Date.now();
  await fn();
  results.push(name);
  console.log(`PASS ${name} (${((Date.now() - t0) / 1000).toFixed(1)} s)`);
}
const shot = (name) => page.screenshot({ path: path.join(artifacts, name), fullPage: true });
const setSpec = (spec) => page.fill('.editor textarea', typeof spec === 'string' ? spec : JSON.stringify(spec, null, 2));

let code = 0;
try {
  const first = await api('POST', '/v1/jobs', { ...medium, name: 'browser-first' }); // still running when the page opens

  await run('token prompt, then the job list', async () => {
    await page.goto(`${daemon.url}/`);
    if (daemon.token) {
      await page.waitForSelector('#token-dialog[open]', { timeout: 15000 });
      await page.fill('#token-input', 'wrong-token');
      await page.click('#token-dialog button[type=submit]');
      await page.waitForFunction(() => /refused/.test(document.getElementById('token-reason').textContent), null, { timeout: 15000 });
      await shot('token-prompt.png');
      await page.fill('#token-input', daemon.token);
      await page.click('#token-dialog button[type=submit]');
    }
    await page.waitForSelector(`tr[data-id="${first.id}"]`, { timeout: 15000 });
  });

  await run('the list follows a job to succeeded without a reload', async () => {
    const before = await page.$eval(`tr[data-id="${first.id}"]`, (tr) => tr.dataset.state);
    await shot('jobs-running-desktop.png');
    await page.waitForSelector(`tr[data-id="${first.id}"][data-state="succeeded"]`, { timeout: 120000 });
    console.log(`  ${first.id}: ${before} → succeeded`);
    await shot('jobs-desktop.png');
  });

  let jobId;
  await run('submit a tiny job from the submit page (presets load)', async () => {
    await page.click('a.button[href="#/submit"]');
    await page.waitForSelector('.editor textarea');
    await page.waitForFunction(() => /presets|unavailable/.test(document.querySelector('.note')?.textContent || ''), null, { timeout: 15000 });
    const presets = await page.$$eval('#preset option', (o) => o.length - 1);
    console.log(`  ${presets} presets from /v1/scenes`);
    await setSpec(medium);
    await page.click('#submit');
    await page.waitForFunction(() => /^#\/jobs\/.+/.test(location.hash), null, { timeout: 15000 });
    jobId = decodeURIComponent((await page.evaluate(() => location.hash)).split('/')[2]);
  });

  await run('progress bar advances and chart points arrive', async () => {
    const seen = new Set();
    const deadline = Date.now() + 180000;
    let state = '';
    while (Date.now() < deadline) {
      const s = await page.evaluate(() => ({
        pct: Number(document.querySelector('.progressline .bar')?.getAttribute('aria-valuenow') || 0),
        points: Number(document.querySelector('.charts')?.dataset.points || 0),
        state: document.querySelector('.jobhead .state')?.textContent || '',
      }));
      seen.add(s.pct);
      state = s.state;
      if (state === 'succeeded' && s.points > 0) break;
      if (state === 'failed' || state === 'cancelled') throw new Error(`the job ended ${state}`);
      await sleep(150);
    }
    const values = [...seen].sort((a, b) => a - b);
    console.log(`  progress values seen: ${values.join(' ')}`);
    if (state !== 'succeeded') throw new Error(`job still ${state}`);
    if (values[values.length - 1] !== 100 || !values.some((v) => v > 0 && v < 100)) throw new Error('the progress bar did not advance');
    // the saturation line is drawn: count pixels of its colour (#1f5fa8) on the first chart's canvas
    const inked = await page.$eval('.charts canvas', (c) => {
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let n = 0;
      for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - 31) < 40 && Math.abs(d[i + 1] - 95) < 40 && Math.abs(d[i + 2] - 168) < 40 && d[i + 3] > 200) n++;
      return n;
    });
    const charts = await page.$$eval('.charts canvas', (cs) => cs.length);
    console.log(`  ${await page.$eval('.charts', (c) => c.dataset.points)} records in ${charts} charts; ${inked} line pixels in the first`);
    if (inked < 50) throw new Error('the saturation chart has no line');
    await page.waitForSelector('#download');
    await shot('job-desktop.png');
  });

  await run('download the result', async () => {
    const [download] = await Promise.all([page.waitForEvent('download', { timeout: 30000 }), page.click('#download')]);
    const file = path.join(artifacts, 'result.h5');
    await download.saveAs(file);
    const head = fs.readFileSync(file).subarray(0, 8);
    if (!head.equals(Buffer.from([0x89, 0x48, 0x44, 0x46, 0x0d, 0x0a, 0x1a, 0x0a]))) throw new Error('the download is not an HDF5 file');
    console.log(`  ${download.suggestedFilename()}: ${fs.statSync(file).size} bytes`);
  });

  await run('a bad spec shows the validation error at its field', async () => {
    await page.goto(`${daemon.url}/#/submit`);
    await page.waitForSelector('.editor textarea');
    const grains = [tiny.scene.grains[0], { ...tiny.scene.grains[1], radius: -1 }];
    const bad = JSON.stringify({ ...tiny, scene: { ...tiny.scene, grains } }, null, 2);
    await setSpec(bad);
    await page.click('#submit');
    await page.waitForSelector('ul.errors li', { timeout: 15000 });
    const errors = await page.$$eval('ul.errors li', (lis) => lis.map((li) => ({ pointer: li.dataset.pointer, text: li.textContent })));
    console.log(`  errors: ${JSON.stringify(errors)}`);
    const hit = errors.find((e) => e.pointer === '/scene/grains/1/radius');
    if (!hit) throw new Error('no error for /scene/grains/1/radius');
    const badLines = await page.$$eval('.backdrop .line.bad', (ls) => ls.map((l) => ({ n: Number(l.dataset.line), text: l.textContent })));
    const want = bad.split('\n').findIndex((l) => l.includes('"radius": -1')) + 1;
    console.log(`  highlighted lines: ${JSON.stringify(badLines)}; the radius is on line ${want}`);
    if (!badLines.some((l) => l.n === want && l.text.includes('"radius"'))) throw new Error(`line ${want} is not highlighted`);
    const sel = await page.$eval('.editor textarea', (t) => t.value.slice(t.selectionStart, t.selectionEnd));
    if (!sel.includes('radius')) throw new Error(`the caret is not at the field (selection ${JSON.stringify(sel)})`);
    await shot('submit-error-desktop.png');
  });

  await run('cancel a running job', async () => {
    const job = await api('POST', '/v1/jobs', slow);
    await page.goto(`${daemon.url}/#/jobs/${encodeURIComponent(job.id)}`);
    await page.waitForSelector('#cancel', { timeout: 15000 });
    await page.waitForFunction(() => document.querySelector('.jobhead .state')?.textContent === 'running', null, { timeout: 60000 });
    await page.click('#cancel');
    await page.waitForFunction(() => document.querySelector('.jobhead .state')?.textContent === 'cancelled', null, { timeout: 60000 });
    const listed = await api('GET', `/v1/jobs/${encodeURIComponent(job.id)}`);
    if (listed.state !== 'cancelled') throw new Error(`server says ${listed.state}`);
  });

  await run('phone width (390 px)', async () => {
    await page.setViewportSize({ width: 390, height: 844 });
    await page.goto(`${daemon.url}/#/jobs`);
    await page.waitForSelector(`tr[data-id="${first.id}"]`);
    await shot('jobs-phone.png');
    const wide = await page.evaluate(() => document.documentElement.scrollWidth);
    if (wide > 400) throw new Error(`the job list is ${wide}px wide at a 390px viewport`);
    await page.goto(`${daemon.url}/#/jobs/${encodeURIComponent(jobId)}`);
    await page.waitForFunction(() => Number(document.querySelector('.charts')?.dataset.points || 0) > 0, null, { timeout: 30000 });
    await sleep(300);
    await shot('job-phone.png');
    const wide2 = await page.evaluate(() => document.documentElement.scrollWidth);
    if (wide2 > 400) throw new Error(`the job page is ${wide2}px wide at a 390px viewport`);
    await page.goto(`${daemon.url}/#/submit`);
    await page.waitForSelector('.editor textarea');
    await shot('submit-phone.png');
  });

  if (pageErrors.length) throw new Error(`errors in the page: ${pageErrors.join('; ')}`);
  console.log(`all ${results.length} steps passed; screenshots in ${artifacts}`);
} catch (err) {
  code = 1;
  console.log(`FAIL ${step}: ${err.message}`);
  await page.screenshot({ path: path.join(artifacts, 'failure.png'), fullPage: true }).catch(() => {});
  console.log(`screenshot of the failure: ${path.join(artifacts, 'failure.png')}`);
  if (daemon.log()) console.log(`---- meniscusd log (tail) ----\n${daemon.log()}`);
} finally {
  await context.close().catch(() => {});
  fs.rmSync(profile, { recursive: true, force: true });
  daemon.stop();
}
process.exit(code);
