'use strict';
/** The velocity action mode through the Node.js client, against a real server. */
const { after, before, test } = require('node:test');
const assert = require('node:assert/strict');
const { SwarmnavClient, SwarmnavError, decodeTensor, encodeActions, encodeVelocities } = require('..');
const { startServer } = require('./helpers/server');

const TEST_TIMEOUT = { timeout: 30_000 };
const VELOCITY = { actionMode: 'velocity' };
/** @type {import('./helpers/server').RunningServer} */
let server;
/** @type {SwarmnavClient[]} */
const clients = [];

/** A client with a velocity-mode session of `agentCount` agents. */
async function session(agentCount = 4, config = VELOCITY) {
  const client = new SwarmnavClient(server.address, { deadlineMs: 10_000 });
  clients.push(client);
  await client.reset({ agentCount, seed: 2, arenaSize: 40, config });
  return client;
}

/** Each agent's observation field `name`, as rows of a Float32Array. */
function field(client, batch, name) {
  const { offset, size } = client.behaviorSpec.observationFields.find((f) => f.name === name);
  const { observations, obsSize, agentIds } = batch.decisionSteps;
  return [...agentIds.keys()].map((i) => observations.slice(i * obsSize + offset, i * obsSize + offset + size));
}

before(async () => {
  server = await startServer();
});

after(async () => {
  await Promise.all(clients.map((client) => client.close()));
  if (server) assert.equal(await server.stop(), 0);
});

test('velocity mode: a continuous behaviour spec of size 2', TEST_TIMEOUT, async () => {
  const client = await session(4, { ...VELOCITY, speed: 0.8 });
  const spec = client.behaviorSpec;
  assert.equal(spec.actionMode, 'velocity');
  assert.equal(spec.continuousSize, 2);
  assert.deepEqual(spec.continuousNames, ['vx', 'vy']);
  assert.ok(Math.abs(spec.maxSpeed - 0.8) < 1e-12);
  assert.deepEqual(spec.actionNames, []);
  const discrete = await session(4, {});
  assert.equal(discrete.behaviorSpec.actionMode, 'discrete');
  assert.equal(discrete.behaviorSpec.continuousSize, 0);
});

test('velocity mode: moving along the path direction nears the goal, unary and streamed', TEST_TIMEOUT, async () => {
  for (const streamed of [false, true]) {
    const client = await session(4);
    const stream = streamed ? client.stream() : null;
    const step = (actions) => (stream ? stream.step(actions) : client.step(actions));
    let batch = await step(new Float32Array(8)); // zero velocities: everyone stays
    const start = field(client, batch, 'goal_distance').map((d) => d[0]);
    for (let k = 0; k < 3; k++) {
      const pairs = field(client, batch, 'path_direction').map((d) => [d[0], d[1]]); // agent frame, v0 = 1
      batch = await step(pairs);
    }
    const ended = new Set(batch.terminalSteps.agentIds);
    field(client, batch, 'goal_distance').forEach((d, i) => {
      if (!ended.has(i)) assert.ok(d[0] < start[i], `agent ${i} did not near its goal`);
    });
    assert.equal(batch.stepIndex, 4);
    if (stream) await stream.close();
  }
});

test('encodeVelocities: float32 [A, 2] from flat numbers or pairs; mistakes name the field', () => {
  const flat = encodeVelocities(new Float64Array([0.5, -1, 2, 0]), 2);
  assert.equal(flat.dtype, 'DATA_TYPE_FLOAT32');
  assert.deepEqual(flat.shape, [2, 2]);
  assert.deepEqual(decodeTensor(flat), new Float32Array([0.5, -1, 2, 0]));
  assert.deepEqual(decodeTensor(encodeVelocities([[0.5, -1], [2, 0]], 2)), new Float32Array([0.5, -1, 2, 0]));
  assert.throws(() => encodeVelocities([0, 0, 0], 2), { name: 'RangeError', message: /^actions: expected 4 numbers/ });
  assert.throws(() => encodeVelocities([[0, 0]], 2), { name: 'RangeError', message: /^actions: expected 4 numbers/ });
  assert.throws(() => encodeVelocities([[0, 0], [0]], 2), { name: 'RangeError', message: /^actions\[1\]: expected 2 numbers/ });
  assert.throws(() => encodeVelocities([0, 0, NaN, 0], 2), { name: 'RangeError', message: 'actions[1]: NaN is not finite' });
  assert.throws(() => encodeVelocities([0, 0, 0, Infinity], 2), { name: 'RangeError', message: 'actions[1]: Infinity is not finite' });
  assert.throws(() => encodeVelocities([0, '1', 0, 0], 2), { name: 'TypeError', message: /^actions\[0\]: expected a velocity/ });
  assert.throws(() => encodeVelocities('0000', 2), { name: 'TypeError', message: /^actions: expected velocities/ });
});

test('velocity mode: bad actions are caught client side; the session is untouched', TEST_TIMEOUT, async () => {
  const client = await session(4);
  await assert.rejects(client.step([0, 0, 0, 0]), { name: 'RangeError', message: /^actions: expected 8 numbers/ });
  await assert.rejects(client.step([0, 0, 0, 0, 0, 0, NaN, 0]), { name: 'RangeError', message: /^actions\[3\]: NaN/ });
  assert.equal((await client.step(new Float32Array(8))).stepIndex, 1);
});

test('velocity mode: the server refuses the other mode\'s tensor with INVALID_ARGUMENT', TEST_TIMEOUT, async () => {
  const client = await session(4);
  const discrete = { sessionId: client.sessionId, actions: { actions: encodeActions([0, 0, 0, 0], 4, 6) } };
  await assert.rejects(client.call('Step', discrete), (error) => {
    assert.ok(error instanceof SwarmnavError);
    assert.equal(error.codeName, 'INVALID_ARGUMENT');
    assert.match(error.details, /^actions\.actions: this session is in velocity mode/);
    return true;
  });
  const other = await session(4, {});
  const velocities = { sessionId: other.sessionId, actions: { velocities: encodeVelocities(new Float32Array(8), 4) } };
  await assert.rejects(other.call('Step', velocities), { codeName: 'INVALID_ARGUMENT', details: /^actions\.velocities: this session is in discrete mode/ });
  await assert.rejects(session(4, { ...VELOCITY, maskA0: true }), { codeName: 'INVALID_ARGUMENT', details: /^config\.mask_a0: masks discrete actions/ });
  assert.equal((await client.step(new Float32Array(8))).stepIndex, 1);
});
