'use strict';
const { after, before, test } = require('node:test');
const assert = require('node:assert/strict');
const net = require('node:net');
const { SwarmnavClient, SwarmnavError, encodeActions, encodeAgentIds } = require('..');
const { startServer } = require('./helpers/server');

const TEST_TIMEOUT = { timeout: 30_000 };
/** @type {import('./helpers/server').RunningServer} */
let server;
/** @type {SwarmnavClient[]} */
const clients = [];

function connect(options = {}) {
  const client = new SwarmnavClient(server.address, { deadlineMs: 10_000, ...options });
  clients.push(client);
  return client;
}

/** A client with a fresh session of `agentCount` agents. */
async function session(agentCount = 4, options = {}) {
  const client = connect();
  await client.reset({ agentCount, seed: 1, ...options });
  return client;
}

/** A matcher for assert.rejects: a SwarmnavError with this status whose details match. */
function refusal(codeName, details) {
  return (error) => {
    assert.ok(error instanceof SwarmnavError, String(error));
    assert.ok(error instanceof Error);
    assert.equal(error.name, 'SwarmnavError');
    assert.equal(error.codeName, codeName);
    assert.equal(typeof error.code, 'number');
    assert.match(error.details, details);
    assert.equal(error.message, `${codeName}: ${error.details}`);
    return true;
  };
}

before(async () => {
  server = await startServer();
});

after(async () => {
  await Promise.all(clients.map((client) => client.close()));
  if (server) assert.equal(await server.stop(), 0);
});

test('a wrong number of actions is caught client side; the session is untouched', TEST_TIMEOUT, async () => {
  const client = await session(4);
  await assert.rejects(client.step([0, 0, 0]), { name: 'RangeError', message: /^actions: expected 4 values/ });
  await assert.rejects(client.step([0, 0, 0, 9]), { name: 'RangeError', message: /^actions\[3\]: 9 is not an action index/ });
  await assert.rejects(client.step([0, 0, 0, 0.5]), { name: 'TypeError', message: /^actions\[3\]/ });
  await assert.rejects(client.step([0, 0, 0, 0], { agentIds: [0, 1] }), { name: 'RangeError', message: /^agentIds:/ });
  assert.equal((await client.step([0, 0, 0, 0])).stepIndex, 1); // nothing was sent before
});

test('the server refuses bad actions with INVALID_ARGUMENT, as a SwarmnavError with its message', TEST_TIMEOUT, async () => {
  const client = await session(4);
  const request = { sessionId: client.sessionId, actions: { actions: encodeActions([0, 0, 0], 3, client.behaviorSpec.actionCount) } };
  await assert.rejects(client.call('Step', request), (error) => {
    refusal('INVALID_ARGUMENT', /^actions\.actions\.shape: expected \[4\]/)(error);
    assert.equal(error.code, 3);
    return true;
  });
  const wrongIds = { sessionId: client.sessionId, actions: { actions: encodeActions([0, 0, 0, 0], 4, 6), agentIds: encodeAgentIds([0, 1, 2, 2], 4) } };
  await assert.rejects(client.call('Step', wrongIds), refusal('INVALID_ARGUMENT', /agent_ids/));
  assert.equal((await client.step([0, 0, 0, 0])).stepIndex, 1); // a refused request leaves the session as it was

  const masked = await session(3, { config: { maskA0: true } });
  await assert.rejects(masked.step([0, 0, 0]), refusal('INVALID_ARGUMENT', /^actions\./)); // a0 masked: only the server knows
  assert.equal((await masked.step([1, 1, 1])).stepIndex, 1);
});

test('bad reset parameters: INVALID_ARGUMENT or RESOURCE_EXHAUSTED naming the field', TEST_TIMEOUT, async () => {
  const client = connect();
  await assert.rejects(client.reset({ scenario: 'nope' }), refusal('INVALID_ARGUMENT', /^scenario_name: unknown scenario 'nope'/));
  const { limits } = await client.spec();
  await assert.rejects(
    client.reset({ agentCount: limits.maxAgentsPerSession + 1 }),
    refusal('RESOURCE_EXHAUSTED', /max_agents_per_session/),
  );
  assert.equal(client.sessionId, ''); // no session was created
});

test('an unknown session is NOT_FOUND; the client then forgets its session', TEST_TIMEOUT, async () => {
  const client = await session(2);
  const request = { sessionId: 'no-such-session', actions: { actions: encodeActions([0, 0], 2, client.behaviorSpec.actionCount) } };
  await assert.rejects(client.call('Step', request), refusal('NOT_FOUND', /no open session 'no-such-session'/));

  await connect().call('Close', { sessionId: client.sessionId }); // closed behind the client's back
  await assert.rejects(client.step([0, 0]), refusal('NOT_FOUND', /^session_id: no open session/));
  assert.equal(client.sessionId, '');
  await assert.rejects(client.step([0, 0]), refusal('FAILED_PRECONDITION', /call reset\(\) first/));
  await client.close(); // nothing left to close: resolves
});

test('step before reset: the client refuses FAILED_PRECONDITION; the server itself answers NOT_FOUND', TEST_TIMEOUT, async () => {
  const client = connect();
  await assert.rejects(client.step([0]), refusal('FAILED_PRECONDITION', /no session; call reset\(\) first/));
  // Without a session there is no id to send; an empty one names no session on the server.
  const raw = { sessionId: '', actions: { actions: encodeActions([0], 1, 6) } };
  await assert.rejects(client.call('Step', raw), refusal('NOT_FOUND', /^session_id: no open session ''/));
});

test('a refused streamed step ends the stream with its status; the session goes on', TEST_TIMEOUT, async () => {
  const client = await session(3);
  const stream = client.stream();
  assert.equal((await stream.step([0, 0, 0])).stepIndex, 1);
  await assert.rejects(stream.step([0, 0]), RangeError); // client side: nothing sent, the stream goes on
  assert.equal((await stream.step([0, 0, 0])).stepIndex, 2);

  const masked = await session(3, { config: { maskA0: true } });
  const maskedStream = masked.stream();
  await assert.rejects(maskedStream.step([0, 0, 0]), refusal('INVALID_ARGUMENT', /^actions\./));
  await assert.rejects(maskedStream.step([1, 1, 1]), refusal('INVALID_ARGUMENT', /^actions\./)); // the stream is over
  await maskedStream.close();
  assert.equal((await masked.step([1, 1, 1])).stepIndex, 1); // the session was left as it was

  await connect().call('Close', { sessionId: client.sessionId });
  await assert.rejects(stream.step([0, 0, 0]), refusal('NOT_FOUND', /no open session/));
});

test('an unreachable server is UNAVAILABLE', TEST_TIMEOUT, async () => {
  const port = await new Promise((resolve) => {
    const probe = net.createServer().listen(0, '127.0.0.1', () => {
      const { port: free } = probe.address();
      probe.close(() => resolve(free));
    });
  });
  const client = new SwarmnavClient(`127.0.0.1:${port}`, { deadlineMs: 5000 });
  await assert.rejects(client.spec(), refusal('UNAVAILABLE', /ECONNREFUSED|connect/i));
  await client.close();
});

test('call() accepts only the unary rpcs', TEST_TIMEOUT, async () => {
  const client = connect();
  await assert.rejects(client.call('StreamSteps', {}), TypeError);
  await assert.rejects(client.call('toString', {}), TypeError);
  assert.ok((await client.call('GetSpec', {})).defaultBehaviorSpec);
});
