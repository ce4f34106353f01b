// Drives Debian's chromium (headless, through playwright-core) through the viewer page
// against a live server, and prints one JSON line of what it saw.
//
//   node tests/viewer/browser_check.mjs '{"url": "http://127.0.0.1:PORT/", "screenshot": "out.png",
//                                         "token": "...", "world": 0, "agent": 3}'
//
// Every wait is bounded; any failed check exits 1 with the reason on stderr.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const { chromium } = await import(path.join(root, 'node_modules', 'playwright-core', 'index.mjs'));
const options = JSON.parse(process.argv[2]);
const WAIT_MS = 20000;
const CHROMIUM_FLAGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
];

function check(condition, message) {
  if (!condition) throw new Error(message);
}

const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'swarmnav-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: options.chromium || '/usr/bin/chromium',
  headless: true,
  args: CHROMIUM_FLAGS,
  viewport: { width: 1180, height: 820 },
  timeout: WAIT_MS,
});
const result = {};
try {
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (err) => errors.push(String(err)));
  page.on('console', (msg) => { if (msg.type() === 'error') errors.push(msg.text()); });
  const query = new URLSearchParams();
  if (options.token) query.set('token', options.token);
  if (options.world) query.set('world', String(options.world));
  await page.goto(`${options.url}?${query}`, { timeout: WAIT_MS });
  result.url = page.url();
  check(!result.url.includes('token='), `the token stayed in the address bar: ${result.url}`);
  const debug = () => page.evaluate(() => ({ ...window.swarmnavViewer }));

  // Agents are drawn, and the frames keep coming.
  await page.waitForFunction(() => window.swarmnavViewer.framesDrawn >= 3 && window.swarmnavViewer.agentsDrawn > 0,
    null, { timeout: WAIT_MS });
  const first = await debug();
  result.agentsDrawn = first.agentsDrawn;
  result.world = first.world;
  // Pixels of the navigate colour (#1f77b4) on the canvas: agents really are painted.
  result.agentPixels = await page.evaluate(() => {
    const canvas = document.getElementById('arena');
    const data = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
    let count = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (Math.abs(data[i] - 0x1f) < 8 && Math.abs(data[i + 1] - 0x77) < 8 && Math.abs(data[i + 2] - 0xb4) < 8) count++;
    }
    return count;
  });
  check(result.agentPixels > 20, `no agent pixels on the canvas (${result.agentPixels})`);
  const stepText = async () => Number(await page.textContent('#s-step'));
  const step0 = await stepText();
  const trials0 = await page.textContent('#s-trials');
  await page.waitForFunction((s) => Number(document.getElementById('s-step').textContent) > s + 10, step0,
    { timeout: WAIT_MS });
  await page.waitForFunction((t) => document.getElementById('s-trials').textContent !== t, trials0,
    { timeout: WAIT_MS });
  await page.waitForFunction(() => Number(document.getElementById('s-rate').textContent) > 0, null, { timeout: WAIT_MS });
  result.stepsMoved = (await stepText()) - step0;
  // The frame copied when the viewer connected carries no actions: every agent drawn hollow.
  result.firstFrameNoAction = (await debug()).firstFrameNoAction;
  check(result.firstFrameNoAction === first.agentsDrawn,
    `the first frame had ${result.firstFrameNoAction} of ${first.agentsDrawn} agents without an action`);
  // The session picker's entry follows the frames' step number.
  await page.waitForFunction(() => {
    const option = document.querySelector('#session option:checked');
    const match = option && option.textContent.match(/step (\d+)/);
    return match && Number(match[1]) === Number(document.getElementById('s-step').textContent);
  }, null, { timeout: WAIT_MS });
  result.trials = await page.textContent('#s-trials');
  result.rate = Number(await page.textContent('#s-rate'));
  result.success = await page.textContent('#s-success');

  // The navmesh layer toggles on.
  check((await debug()).trianglesDrawn === 0, 'the navmesh is drawn before it is switched on');
  await page.click('#layer-navmesh');
  await page.waitForFunction(() => window.swarmnavViewer.trianglesDrawn > 0, null, { timeout: WAIT_MS });
  result.trianglesDrawn = (await debug()).trianglesDrawn;

  // A click on an agent selects it and draws its rays (the agents move: retry a few times).
  const agent = options.agent ?? 0;
  for (let attempt = 0; attempt < 8; attempt++) {
    const at = await page.evaluate((a) => window.swarmnavViewer.agentOnScreen(a), agent);
    check(at !== null, 'no frame to click on');
    await page.mouse.click(at[0], at[1]);
    try {
      await page.waitForFunction(() => window.swarmnavViewer.raysDrawn > 0, null, { timeout: 2000 });
    } catch {
      continue;
    }
    break;
  }
  const selected = await debug();
  result.selected = selected.selected;
  result.raysDrawn = selected.raysDrawn;
  check(selected.selected >= 0 && selected.raysDrawn > 0, `no agent selected with rays: ${JSON.stringify(selected)}`);
  result.selectedText = await page.textContent('#s-selected');
  await page.waitForTimeout(300);
  if (options.screenshot) await page.screenshot({ path: options.screenshot });
  result.errors = errors;
  check(errors.length === 0, `page errors: ${errors.join('; ')}`);
  process.stdout.write(`${JSON.stringify(result)}\n`);
} catch (err) {
  process.stderr.write(`browser check failed: ${err.message}\n${JSON.stringify(result)}\n`);
  process.exitCode = 1;
} finally {
  await context.close();
  fs.rmSync(profile, { recursive: true, force: true });
}
