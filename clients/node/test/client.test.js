'use strict';
const { after, before, test } = require('node:test');
const assert = require('node:assert/strict');
const { SwarmnavClient } = require('..');
const { startServer } = require('./helpers/server');

const TEST_TIMEOUT = { timeout: 30_000 };
/** @type {import('./helpers/server').RunningServer} */
let server;
/** @type {SwarmnavClient[]} */
const clients = [];

/** A client closed by the `after` hook (close is idempotent). */
function connect() {
  const client = new SwarmnavClient(server.address, { deadlineMs: 10_000 });
  clients.push(client);
  return client;
}

/** Deterministic allowed actions: a small LCG picks one of each agent's allowed actions. */
function randomPolicy(seed) {
  let state = seed >>> 0;
  return (batch) => {
    const { agentIds, actionMask } = batch.decisionSteps;
    const actions = new Int32Array(agentIds.length);
    const count = actionMask.length / agentIds.length; // the action count
    for (let i = 0; i < actions.length; i++) {
      const allowed = [...Array(count).keys()].filter((a) => actionMask[i * count + a] === 1);
      state = (Math.imul(state, 1664525) + 1013904223) >>> 0;
      actions[i] = allowed[state % allowed.length];
    }
    return actions;
  };
}

before(async () => {
  server = await startServer();
});

after(async () => {
  await Promise.all(clients.map((client) => client.close()));
  if (server) assert.equal(await server.stop(), 0);
});

test('spec: protocol, six actions, observation fields that tile the observation', TEST_TIMEOUT, async () => {
  const spec = await connect().spec();
  assert.ok(spec.protocolVersion >= 1);
  assert.equal(typeof spec.serverVersion, 'string');
  const behavior = spec.defaultBehaviorSpec;
  assert.deepEqual(behavior.actionNames, ['navigate', 'stay', 'forward', 'turn_left', 'turn_right', 'backward']);
  assert.equal(behavior.actionCount, 6);
  assert.equal(behavior.observationDtype, 'float32');
  let end = 0;
  for (const field of behavior.observationFields) {
    assert.equal(field.offset, end, field.name);
    assert.ok(field.size > 0 && field.low <= field.high, field.name);
    end += field.size;
  }
  assert.equal(end, behavior.observationSize);
  assert.ok(spec.scenarioNames.includes('basic'));
  assert.ok(spec.limits.maxAgentsPerSession > 0 && spec.limits.maxSessions > 0);
  assert.equal(spec.defaultConfig.turnUnit, 'degrees');
  assert.equal(typeof spec.defaultConfig.rayCount, 'number');
  assert.equal(typeof spec.defaultConfig.rewards.arrival, 'number');
});

test('listScenarios: every scenario of the spec, sorted, with a definition', TEST_TIMEOUT, async () => {
  const client = connect();
  const [scenarios, spec] = [await client.listScenarios(), await client.spec()];
  const names = scenarios.map((s) => s.name);
  assert.deepEqual(names, [...names].sort());
  assert.deepEqual(names, [...spec.scenarioNames].sort());
  for (const scenario of scenarios) {
    assert.ok(scenario.defaultAgentCount > 0 && scenario.arenaSize > 0, scenario.name);
    assert.ok(scenario.definition.length > 0, scenario.name);
  }
});

test('reset: agents x worlds decision steps with finite observations of the spec size', TEST_TIMEOUT, async () => {
  const client = connect();
  const spec = await client.spec();
  const batch = await client.reset({ scenario: 'basic', agentCount: 6, worldCount: 2, seed: 3 });
  const size = spec.defaultBehaviorSpec.observationSize;
  const { decisionSteps, terminalSteps } = batch;
  assert.match(client.sessionId, /^\S+$/);
  assert.equal(client.agentCount, 12);
  assert.deepEqual(client.behaviorSpec, spec.defaultBehaviorSpec);
  assert.ok(decisionSteps.agentIds instanceof Int32Array);
  assert.deepEqual([...decisionSteps.agentIds], [...Array(12).keys()]);
  assert.ok(decisionSteps.observations instanceof Float32Array);
  assert.equal(decisionSteps.obsSize, size);
  assert.equal(decisionSteps.observations.length, 12 * size);
  assert.ok(decisionSteps.observations.every(Number.isFinite));
  assert.deepEqual(decisionSteps.rewards, new Float32Array(12));
  assert.ok(decisionSteps.actionMask instanceof Uint8Array);
  assert.equal(decisionSteps.actionMask.length, 12 * 6);
  assert.equal(terminalSteps.agentIds.length, 0);
  assert.equal(terminalSteps.observations.length, 0);
  assert.deepEqual(terminalSteps.outcomes, []);
  assert.deepEqual(batch.trials, []);
  assert.ok(batch.seenAgentCounts instanceof Int32Array && batch.seenAgentCounts.length === 12);
  assert.equal(batch.stepIndex, 0);

  const sessionId = client.sessionId;
  const again = await client.reset({ agentCount: 4, seed: 3 }); // re-initialises the same session
  assert.equal(client.sessionId, sessionId);
  assert.equal(client.agentCount, 4);
  assert.equal(again.decisionSteps.agentIds.length, 4);
});

test('300 steps: trials end, their records match the terminal steps', TEST_TIMEOUT, async () => {
  const client = connect();
  await client.reset({ scenario: 'basic', agentCount: 80, seed: 0 });
  const actions = new Int32Array(80); // a0 = navigate
  let ended = 0;
  for (let step = 1; step <= 300; step++) {
    const batch = await client.step(actions);
    const { decisionSteps, terminalSteps, trials } = batch;
    assert.equal(batch.stepIndex, step);
    assert.equal(decisionSteps.agentIds.length, 80);
    const k = terminalSteps.agentIds.length;
    assert.equal(terminalSteps.observations.length, k * terminalSteps.obsSize);
    assert.equal(terminalSteps.rewards.length, k);
    assert.deepEqual(trials.map((t) => t.agentId), [...terminalSteps.agentIds]);
    assert.deepEqual(trials.map((t) => t.outcome), terminalSteps.outcomes);
    assert.deepEqual(terminalSteps.interrupted, terminalSteps.outcomes.map((o) => o === 'OUTCOME_TIMEOUT'));
    for (const trial of trials) {
      assert.match(trial.outcome, /^OUTCOME_(ARRIVED|COLLIDED_AGENT|COLLIDED_STATIC|TIMEOUT)$/);
      assert.ok(trial.stepCount >= 1 && trial.stepCount <= step);
      assert.ok(Number.isFinite(trial.start.x) && Number.isFinite(trial.goal.y) && trial.shortestLength > 0);
    }
    ended += k;
  }
  assert.ok(ended > 0, 'no trial ended in 300 steps');
});

test('float16 and uint8 observations decode close to float32 ones of the same seed', TEST_TIMEOUT, async () => {
  const byDtype = {};
  for (const observationDtype of ['float32', 'float16', 'uint8']) {
    const client = connect();
    const batches = [await client.reset({ agentCount: 20, seed: 11, observationDtype })];
    assert.equal(client.behaviorSpec.observationDtype, observationDtype);
    for (let i = 0; i < 20; i++) batches.push(await client.step(new Int32Array(20)));
    byDtype[observationDtype] = { batches, spec: client.behaviorSpec };
  }
  const { spec } = byDtype.float32;
  const size = spec.observationSize;
  const scale = new Float32Array(size); // uint8 step per element: (high - low) / 255
  for (const field of spec.observationFields) scale.fill((field.high - field.low) / 255, field.offset, field.offset + field.size);
  let largestHalfError = 0;
  let largestQuantisedError = 0;
  byDtype.float32.batches.forEach((exact, step) => {
    const half = byDtype.float16.batches[step];
    const quantised = byDtype.uint8.batches[step];
    assert.deepEqual(half.decisionSteps.agentIds, exact.decisionSteps.agentIds);
    assert.deepEqual(quantised.terminalSteps.agentIds, exact.terminalSteps.agentIds);
    const f = exact.decisionSteps.observations;
    const h = half.decisionSteps.observations;
    const q = quantised.decisionSteps.observations;
    assert.ok(h instanceof Float32Array && q instanceof Float32Array);
    for (let i = 0; i < f.length; i++) {
      assert.ok(Math.abs(h[i] - f[i]) <= 1e-3 * Math.abs(f[i]) + 1e-7, `float16 [${step}][${i}]: ${h[i]} vs ${f[i]}`);
      assert.ok(Math.abs(q[i] - f[i]) <= scale[i % size] / 2 + 1e-6, `uint8 [${step}][${i}]: ${q[i]} vs ${f[i]}`);
      largestHalfError = Math.max(largestHalfError, Math.abs(h[i] - f[i]));
      largestQuantisedError = Math.max(largestQuantisedError, Math.abs(q[i] - f[i]));
    }
  });
  assert.ok(largestHalfError > 0 && largestQuantisedError > 0, 'the reduced dtypes were not used');
});

test('a stream gives the same batches as unary steps for the same seed, also with steps outstanding', TEST_TIMEOUT, async () => {
  const unary = connect();
  const streamed = connect();
  const options = { scenario: 'basic', agentCount: 30, worldCount: 2, seed: 5 };
  const unaryBatches = [await unary.reset(options)];
  assert.deepEqual(await streamed.reset(options), unaryBatches[0]);
  const policy = randomPolicy(1);
  const actionLog = [];
  for (let i = 0; i < 60; i++) {
    actionLog.push(policy(unaryBatches.at(-1)));
    unaryBatches.push(await unary.step(actionLog.at(-1)));
  }
  const stream = streamed.stream();
  for (let i = 0; i < 50; i++) assert.deepEqual(await stream.step(actionLog[i]), unaryBatches[i + 1], `step ${i + 1}`);
  const outstanding = actionLog.slice(50).map((actions) => stream.step(actions)); // 10 in flight
  assert.deepEqual(await Promise.all(outstanding), unaryBatches.slice(51));
  await stream.close();
  await assert.rejects(stream.step(actionLog[0]), /StepStream is closed/);
  const next = policy(unaryBatches.at(-1));
  assert.deepEqual(await streamed.step(next), await unary.step(next)); // unary steps go on after the stream
});

test('agentIds: actions in any order of agent ids', TEST_TIMEOUT, async () => {
  const inOrder = connect();
  const shuffled = connect();
  const first = await inOrder.reset({ agentCount: 8, seed: 2 });
  await shuffled.reset({ agentCount: 8, seed: 2 });
  const actions = randomPolicy(7)(first);
  const ids = [...first.decisionSteps.agentIds].reverse();
  const reversed = ids.map((id) => actions[id]);
  assert.deepEqual(await shuffled.step(reversed, { agentIds: ids }), await inOrder.step(actions));
});

test('close: ends the session on the server and is idempotent', TEST_TIMEOUT, async () => {
  const client = connect();
  await client.reset({ agentCount: 2 });
  const sessionId = client.sessionId;
  const stream = client.stream();
  await stream.step([0, 0]);
  await Promise.all([client.close(), client.close()]);
  await client.close();
  assert.equal(client.sessionId, '');
  await assert.rejects(stream.step([0, 0]), /StepStream is closed/);
  await assert.rejects(client.step([0, 0]), /SwarmnavClient is closed/);
  const other = connect();
  await assert.rejects(other.call('Close', { sessionId }), { codeName: 'NOT_FOUND' });
  await connect().close(); // a client that never reset
});

test('maskBlockedMoves: the action mask changes per agent and step, and the server refuses a masked move', TEST_TIMEOUT, async () => {
  const client = connect();
  let batch = await client.reset({ agentCount: 6, arenaSize: 40, seed: 11, config: { maskBlockedMoves: true } });
  const backwardAllowed = () => [...Array(6).keys()].map((i) => batch.decisionSteps.actionMask[i * 6 + 5] === 1);
  for (let step = 0; step < 60 && backwardAllowed().every(Boolean); step++) {
    batch = await client.step(new Int32Array(6).fill(5)); // back away until a border blocks someone
  }
  const blocked = backwardAllowed().indexOf(false);
  assert.ok(blocked >= 0);
  const actions = new Int32Array(6).fill(1);
  actions[blocked] = 5;
  await assert.rejects(client.step(actions), (error) => {
    assert.equal(error.codeName, 'INVALID_ARGUMENT');
    assert.match(error.details, new RegExp(`actions\\.actions\\[${blocked}\\].*masked`));
    return true;
  });
  assert.equal((await client.step(new Int32Array(6).fill(1))).decisionSteps.agentIds.length, 6);
});

test('maskContactMoves: navigate is masked where it could end in contact, and refused', TEST_TIMEOUT, async () => {
  const client = connect();
  const n = 20;
  let batch = await client.reset({ scenario: 'circle_transport', agentCount: n, seed: 3, config: { maskContactMoves: true } });
  const navigateAllowed = () => [...Array(n).keys()].map((i) => batch.decisionSteps.actionMask[i * 6] === 1);
  for (let step = 0; step < 200 && navigateAllowed().every(Boolean); step++) {
    batch = await client.step(new Int32Array(n).fill(0)); // all to the far side, through the centre
  }
  const stopped = navigateAllowed().indexOf(false);
  assert.ok(stopped >= 0);
  const actions = Int32Array.from(navigateAllowed(), (allowed) => (allowed ? 0 : 1));
  actions[stopped] = 0;
  await assert.rejects(client.step(actions), (error) => {
    assert.equal(error.codeName, 'INVALID_ARGUMENT');
    assert.match(error.details, new RegExp(`actions\\.actions\\[${stopped}\\].*masked`));
    return true;
  });
  actions[stopped] = 1;
  assert.equal((await client.step(actions)).decisionSteps.agentIds.length, n);
  await client.close();
});
