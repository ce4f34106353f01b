#!/usr/bin/env node
'use strict';
/**
 * The "always a0" policy: every agent navigates (action 0) every step; counts how the
 * trials that ended went.
 *
 *   node examples/navigate.js --address HOST:PORT [--scenario basic] [--agents 80]
 *     [--worlds 1] [--seed 0] [--steps 500] [--json]
 *
 * --json prints one line: {"scenario", "agents", "worlds", "seed", "steps", "trials",
 * "arrived", "collided", "timeouts", "success_rate", "collision_rate"} (rates null when
 * no trial ended). Exit status 2 for bad arguments, 1 when a call fails.
 */
const { parseArgs } = require('node:util');
const path = require('node:path');
const { SwarmnavClient, SwarmnavError } = require('..');

const PROGRAM = path.basename(__filename);
const USAGE = `usage: node examples/${PROGRAM} --address HOST:PORT [--scenario basic] [--agents 80] `
  + '[--worlds 1] [--seed 0] [--steps 500] [--json]';

/** A bad command line: printed with the usage, exit status 2. */
class UsageError extends Error {}

/**
 * The integer option `name` in [low, high].
 * @param {string} name
 * @param {string} text
 * @param {number} low
 * @param {number} high
 * @returns {number}
 */
function integerOption(name, text, low, high) {
  const value = /^\d+$/.test(text) ? Number(text) : NaN;
  if (!(value >= low && value <= high)) throw new UsageError(`--${name}: expected an integer in [${low}, ${high}], got ${JSON.stringify(text)}`);
  return value;
}

/**
 * @param {string[]} argv
 * @returns {{address: string, scenario: string, agents: number, worlds: number, seed: number, steps: number, json: boolean}}
 */
function parseArguments(argv) {
  let values;
  try {
    ({ values } = parseArgs({
      args: argv,
      strict: true,
      allowPositionals: false,
      options: {
        address: { type: 'string' },
        scenario: { type: 'string', default: 'basic' },
        agents: { type: 'string', default: '80' },
        worlds: { type: 'string', default: '1' },
        seed: { type: 'string', default: '0' },
        steps: { type: 'string', default: '500' },
        json: { type: 'boolean', default: false },
      },
    }));
  } catch (error) {
    throw new UsageError(/** @type {Error} */ (error).message);
  }
  if (!values.address) throw new UsageError('--address HOST:PORT is required');
  if (!values.scenario) throw new UsageError('--scenario: expected a scenario name');
  return {
    address: values.address,
    scenario: values.scenario,
    agents: integerOption('agents', values.agents, 1, 2 ** 32 - 1),
    worlds: integerOption('worlds', values.worlds, 1, 2 ** 32 - 1),
    seed: integerOption('seed', values.seed, 0, 2 ** 32 - 1),
    steps: integerOption('steps', values.steps, 0, Number.MAX_SAFE_INTEGER),
    json: values.json,
  };
}

/**
 * Run the policy; the tallies of the trials that ended.
 * @param {ReturnType<typeof parseArguments>} options
 */
async function navigate({ address, scenario, agents, worlds, seed, steps }) {
  const client = new SwarmnavClient(address);
  const counts = { trials: 0, arrived: 0, collided: 0, timeouts: 0 };
  try {
    const first = await client.reset({ scenario, agentCount: agents, worldCount: worlds, seed });
    const actions = new Int32Array(first.decisionSteps.agentIds.length); // all a0 = navigate
    for (let i = 0; i < steps; i++) {
      const batch = await client.step(actions);
      for (const outcome of batch.terminalSteps.outcomes) {
        counts.trials += 1;
        if (outcome === 'OUTCOME_ARRIVED') counts.arrived += 1;
        else if (outcome === 'OUTCOME_COLLIDED_AGENT' || outcome === 'OUTCOME_COLLIDED_STATIC') counts.collided += 1;
        else if (outcome === 'OUTCOME_TIMEOUT') counts.timeouts += 1;
      }
    }
  } finally {
    await client.close();
  }
  return counts;
}

async function main() {
  let options;
  try {
    options = parseArguments(process.argv.slice(2));
  } catch (error) {
    if (!(error instanceof UsageError)) throw error;
    process.stderr.write(`${PROGRAM}: ${error.message}\n${USAGE}\n`);
    return 2;
  }
  let counts;
  try {
    counts = await navigate(options);
  } catch (error) {
    if (!(error instanceof SwarmnavError)) throw error;
    process.stderr.write(`${PROGRAM}: ${error.message}\n`);
    return 1;
  }
  const rate = (/** @type {number} */ count) => (counts.trials === 0 ? null : count / counts.trials);
  const summary = {
    scenario: options.scenario,
    agents: options.agents,
    worlds: options.worlds,
    seed: options.seed,
    steps: options.steps,
    trials: counts.trials,
    arrived: counts.arrived,
    collided: counts.collided,
    timeouts: counts.timeouts,
    success_rate: rate(counts.arrived),
    collision_rate: rate(counts.collided),
  };
  if (options.json) {
    process.stdout.write(`${JSON.stringify(summary)}\n`);
  } else {
    const percent = (/** @type {number|null} */ value) => (value === null ? 'n/a' : `${(100 * value).toFixed(1)}%`);
    process.stdout.write(
      `${summary.scenario}: ${summary.worlds} world(s) x ${summary.agents} agents, seed ${summary.seed}, `
        + `${summary.steps} steps of "always a0"\n`
        + `trials ended: ${summary.trials} (arrived ${summary.arrived}, collided ${summary.collided}, `
        + `timeouts ${summary.timeouts})\n`
        + `success rate ${percent(summary.success_rate)}, collision rate ${percent(summary.collision_rate)}\n`,
    );
  }
  return 0;
}

main().then(
  (code) => {
    process.exitCode = code;
  },
  (error) => {
    process.stderr.write(`${PROGRAM}: ${error?.stack ?? error}\n`);
    process.exitCode = 1;
  },
);
