'use strict';
const { after, before, test } = require('node:test');
const assert = require('node:assert/strict');
const path = require('node:path');
const { execFile } = require('node:child_process');
const { SwarmnavClient } = require('..');
const { startServer } = require('./helpers/server');

const TEST_TIMEOUT = { timeout: 60_000 };
const SCRIPT = path.join(__dirname, '../examples/navigate.js');
const KEYS = [
  'scenario', 'agents', 'worlds', 'seed', 'steps', 'trials', 'arrived', 'collided', 'timeouts',
  'success_rate', 'collision_rate',
];
/** @type {import('./helpers/server').RunningServer} */
let server;

/**
 * Run the example; resolves with its exit code, stdout and stderr (killed after 30 s).
 * @param {string[]} args
 * @returns {Promise<{code: number|null, stdout: string, stderr: string}>}
 */
function navigate(args) {
  return new Promise((resolve) => {
    execFile(process.execPath, [SCRIPT, ...args], { timeout: 30_000 }, (error, stdout, stderr) => {
      resolve({ code: error ? error.code ?? null : 0, stdout, stderr });
    });
  });
}

before(async () => {
  server = await startServer();
});

after(async () => {
  if (server) assert.equal(await server.stop(), 0);
});

test('--json prints one line of the documented keys; trials = arrived + collided + timeouts', TEST_TIMEOUT, async () => {
  const { code, stdout, stderr } = await navigate(['--address', server.address, '--steps', '200', '--seed', '4', '--json']);
  assert.equal(code, 0, stderr);
  const lines = stdout.split('\n');
  assert.equal(lines.length, 2);
  assert.equal(lines[1], '');
  const summary = JSON.parse(lines[0]);
  assert.deepEqual(Object.keys(summary), KEYS);
  assert.deepEqual(
    { scenario: summary.scenario, agents: summary.agents, worlds: summary.worlds, seed: summary.seed, steps: summary.steps },
    { scenario: 'basic', agents: 80, worlds: 1, seed: 4, steps: 200 },
  );
  for (const key of ['trials', 'arrived', 'collided', 'timeouts']) assert.ok(Number.isInteger(summary[key]) && summary[key] >= 0, key);
  assert.ok(summary.trials > 0);
  assert.equal(summary.trials, summary.arrived + summary.collided + summary.timeouts);
  assert.equal(summary.success_rate, summary.arrived / summary.trials);
  assert.equal(summary.collision_rate, summary.collided / summary.trials);

  // The same seed stepped here gives the same tallies.
  const client = new SwarmnavClient(server.address);
  try {
    await client.reset({ scenario: 'basic', agentCount: 80, seed: 4 });
    const outcomes = [];
    for (let i = 0; i < 200; i++) outcomes.push(...(await client.step(new Int32Array(80))).terminalSteps.outcomes);
    const count = (...names) => outcomes.filter((o) => names.includes(o)).length;
    assert.equal(summary.trials, outcomes.length);
    assert.equal(summary.arrived, count('OUTCOME_ARRIVED'));
    assert.equal(summary.collided, count('OUTCOME_COLLIDED_AGENT', 'OUTCOME_COLLIDED_STATIC'));
    assert.equal(summary.timeouts, count('OUTCOME_TIMEOUT'));
  } finally {
    await client.close();
  }
});

test('rates are null when no trial ended; the options reach the server', TEST_TIMEOUT, async () => {
  const { code, stdout, stderr } = await navigate([
    '--address', server.address, '--scenario', 'four_wall', '--agents', '5', '--worlds', '2', '--steps', '0', '--json',
  ]);
  assert.equal(code, 0, stderr);
  assert.deepEqual(JSON.parse(stdout), {
    scenario: 'four_wall', agents: 5, worlds: 2, seed: 0, steps: 0, trials: 0, arrived: 0, collided: 0, timeouts: 0,
    success_rate: null, collision_rate: null,
  });
});

test('without --json: a short human-readable summary', TEST_TIMEOUT, async () => {
  const { code, stdout, stderr } = await navigate(['--address', server.address, '--agents', '20', '--steps', '50']);
  assert.equal(code, 0, stderr);
  assert.match(stdout, /^basic: 1 world\(s\) x 20 agents, seed 0, 50 steps/);
  assert.match(stdout, /trials ended: \d+ \(arrived \d+, collided \d+, timeouts \d+\)/);
  assert.match(stdout, /success rate (\d+\.\d%|n\/a), collision rate (\d+\.\d%|n\/a)/);
});

test('bad arguments: a message on stderr, exit status 2', TEST_TIMEOUT, async () => {
  for (const args of [[], ['--address', server.address, '--agents', 'x'], ['--address', server.address, '--steps', '-1'], ['--bogus']]) {
    const { code, stdout, stderr } = await navigate(args);
    assert.equal(code, 2, args.join(' '));
    assert.equal(stdout, '');
    assert.match(stderr, /^navigate\.js: .+\nusage: /s);
  }
});

test('a refused request: "navigate.js: CODE: message" on stderr, exit status 1', TEST_TIMEOUT, async () => {
  const { code, stdout, stderr } = await navigate(['--address', server.address, '--scenario', 'nope', '--json']);
  assert.equal(code, 1);
  assert.equal(stdout, '');
  assert.match(stderr, /^navigate\.js: INVALID_ARGUMENT: scenario_name: unknown scenario 'nope'/);
});
