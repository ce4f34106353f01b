'use strict';
// Checks made before anything is sent: no server needed (the address is never dialled).
const test = require('node:test');
const assert = require('node:assert/strict');
const { EventEmitter } = require('node:events');
const { SwarmnavClient, SwarmnavError, StepStream, decodeTensor, encodeActions, loadProtocol, DEFAULT_PROTO_DIR } = require('..');
const { messageFromPlain, plainFromMessage } = require('../lib/config');

const UNUSED_ADDRESS = '127.0.0.1:9'; // never called: every case fails before a request

test('the contract is read from the repository proto/ folder, or protoDir / SWARMNAV_PROTO_DIR', () => {
  const protocol = loadProtocol();
  assert.equal(protocol.protoDir, DEFAULT_PROTO_DIR);
  assert.ok('swarmnav.v1.WorldConfig' in protocol.definition);
  assert.equal(loadProtocol(DEFAULT_PROTO_DIR), protocol);
  assert.throws(() => loadProtocol('/nonexistent/proto'), /swarmnav contract not found: \/nonexistent\/proto\/swarmnav\/v1\/simulator\.proto/);
  assert.throws(() => new SwarmnavClient(UNUSED_ADDRESS, { protoDir: '/nonexistent/proto' }), /contract not found/);
});

test('reset options are checked client side, naming the option', async () => {
  const client = new SwarmnavClient(UNUSED_ADDRESS);
  const cases = [
    [{ observationDtype: 'float64' }, RangeError, /^observationDtype: expected one of float32, float16, uint8/],
    [{ agentCount: -1 }, RangeError, /^agentCount: must be in \[0, 4294967295\], got -1$/],
    [{ worldCount: 0 }, RangeError, /^worldCount:/],
    [{ seed: 1.5 }, TypeError, /^seed: expected an integer/],
    [{ seed: 2 ** 32 }, RangeError, /^seed:/],
    [{ scenario: 'basic', inlineScenario: 'name: x' }, TypeError, /give one, not both/],
    [{ scenario: 3 }, TypeError, /^scenario:/],
    [{ arenaSize: -5 }, RangeError, /^arenaSize:/],
    [{ agents: 80 }, TypeError, /^agents: unknown reset option/],
    [{ config: { bogus: 1 } }, TypeError, /^config\.bogus: unknown key \(known: agentRadius, /],
    [{ config: { turnUnit: 'grads' } }, RangeError, /^config\.turnUnit: expected one of degrees, radians, got "grads"$/],
    [{ config: { rayCount: 2.5 } }, TypeError, /^config\.rayCount: expected an integer/],
    [{ config: { ray_count: -1 } }, RangeError, /^config\.ray_count: must be in \[0, 4294967295\]/],
    [{ config: { maskA0: 1 } }, TypeError, /^config\.maskA0: expected a boolean/],
    [{ config: { rewards: { step: '0' } } }, TypeError, /^config\.rewards\.step: expected a number/],
    [{ config: [] }, TypeError, /^config: expected an object/],
  ];
  for (const [options, kind, message] of cases) {
    await assert.rejects(client.reset(options), (error) => {
      assert.ok(error instanceof kind, `${JSON.stringify(options)}: ${error}`);
      assert.match(error.message, message);
      return true;
    });
  }
  await client.close();
});

test('world config: camelCase or snake_case keys, enums by short name, back to plain data', () => {
  const { definition } = loadProtocol();
  const message = messageFromPlain(
    definition, 'WorldConfig',
    { ray_range: 10, turnUnit: 'radians', observation: 'OBSERVATION_PRESET_PAPER', mask_a0: true, rewards: { step: 0 } },
    'config',
  );
  assert.deepEqual(message, {
    rayRange: 10, turnUnit: 'TURN_UNIT_RADIANS', observation: 'OBSERVATION_PRESET_PAPER', maskA0: true, rewards: { step: 0 },
  });
  assert.deepEqual(
    plainFromMessage(definition, 'WorldConfig', { ...message, turnUnit: 'TURN_UNIT_UNSPECIFIED', _rayRange: 'rayRange' }),
    { rayRange: 10, observation: 'paper', maskA0: true, rewards: { step: 0 } },
  );
});

test('a step before reset is refused by the client with FAILED_PRECONDITION; nothing is sent', async () => {
  const client = new SwarmnavClient(UNUSED_ADDRESS);
  await assert.rejects(client.step([0]), (error) => {
    assert.ok(error instanceof SwarmnavError);
    assert.equal(error.code, 9);
    assert.equal(error.codeName, 'FAILED_PRECONDITION');
    assert.match(error.details, /no session; call reset\(\) first/);
    return true;
  });
  assert.throws(() => client.stream(), { codeName: 'FAILED_PRECONDITION' });
  await client.close();
  await assert.rejects(client.step([0]), /SwarmnavClient is closed/);
  await assert.rejects(client.spec(), /SwarmnavClient is closed/);
});

test('constructor arguments are checked', () => {
  assert.throws(() => new SwarmnavClient(''), TypeError);
  assert.throws(() => new SwarmnavClient(UNUSED_ADDRESS, { deadlineMs: 0 }), RangeError);
  assert.throws(() => new SwarmnavClient(UNUSED_ADDRESS, { deadlineMs: '5' }), RangeError);
});

/** A stand-in for a grpc-js duplex call: records writes, answers when told. */
class FakeCall extends EventEmitter {
  written = [];
  ended = false;
  cancelled = false;
  write(request) { this.written.push(request); }
  end() { this.ended = true; }
  cancel() {
    this.cancelled = true;
    this.emit('error', Object.assign(new Error('cancelled'), { code: 1, details: 'Cancelled on client' }));
    this.emit('status', { code: 1 });
  }
  finish() {
    this.emit('end');
    this.emit('status', { code: 0 });
  }
}

/** A minimal valid StepBatch of one agent with step index `stepIndex`. */
function fakeBatch(stepIndex) {
  const tensor = (dtype, shape, bytes) => ({ dtype, shape, data: Buffer.alloc(bytes), scale: [], offset: [] });
  return {
    batch: {
      decisionSteps: {
        agentIds: tensor('DATA_TYPE_INT32', [1], 4),
        observations: tensor('DATA_TYPE_FLOAT32', [1, 2], 8),
        rewards: tensor('DATA_TYPE_FLOAT32', [1], 4),
        actionMask: tensor('DATA_TYPE_BOOL', [1, 6], 6),
      },
      terminalSteps: {
        agentIds: tensor('DATA_TYPE_INT32', [0], 0),
        observations: tensor('DATA_TYPE_FLOAT32', [0, 2], 0),
        rewards: tensor('DATA_TYPE_FLOAT32', [0], 0),
        outcomes: [],
        interrupted: [],
      },
      trials: [],
      seenAgentCounts: tensor('DATA_TYPE_INT32', [1], 4),
      stepIndex,
    },
  };
}

const buildRequest = (actions) => ({ sessionId: 's', actions: { actions: encodeActions(actions, 1, 6) } });

test('StepStream: outstanding steps are answered first in, first out', async () => {
  const call = new FakeCall();
  const stream = new StepStream(call, { buildRequest, deadlineMs: 5000 });
  const steps = [stream.step([0]), stream.step([1]), stream.step([2])];
  await new Promise(setImmediate);
  assert.equal(call.written.length, 3);
  for (const index of [1, 2, 3]) call.emit('data', fakeBatch(index));
  assert.deepEqual((await Promise.all(steps)).map((batch) => batch.stepIndex), [1, 2, 3]);
  await assert.rejects(stream.step([6]), RangeError); // checked before writing
  assert.equal(call.written.length, 3);
  const closed = stream.close();
  assert.ok(call.ended);
  call.finish();
  await closed;
  await assert.rejects(stream.step([0]), /StepStream is closed/);
});

test('StepStream: a step with no answer within deadlineMs rejects DEADLINE_EXCEEDED and cancels the call', async () => {
  const call = new FakeCall();
  const stream = new StepStream(call, { buildRequest, deadlineMs: 50 });
  const started = Date.now();
  const first = stream.step([0]);
  const second = stream.step([0]);
  await assert.rejects(first, { name: 'SwarmnavError', codeName: 'DEADLINE_EXCEEDED', message: /no StreamSteps response within 50 ms/ });
  await assert.rejects(second, { codeName: 'DEADLINE_EXCEEDED' });
  assert.ok(Date.now() - started < 2000);
  assert.ok(call.cancelled);
  await assert.rejects(stream.step([0]), { codeName: 'DEADLINE_EXCEEDED' });
  await stream.finished;
});

test('StepStream: a refusal rejects the outstanding steps and every later one with its status', async () => {
  const call = new FakeCall();
  const stream = new StepStream(call, { buildRequest, deadlineMs: 5000 });
  const first = stream.step([0]);
  const second = stream.step([0]);
  call.emit('data', fakeBatch(1));
  call.emit('error', Object.assign(new Error('x'), { code: 3, details: 'actions.actions: bad' }));
  call.emit('status', { code: 3 });
  assert.equal((await first).stepIndex, 1);
  await assert.rejects(second, { codeName: 'INVALID_ARGUMENT', details: 'actions.actions: bad', message: 'INVALID_ARGUMENT: actions.actions: bad' });
  await assert.rejects(stream.step([0]), { codeName: 'INVALID_ARGUMENT' });
  await stream.close();
});

test('StepStream: a stream that ends with steps unanswered rejects them', async () => {
  const call = new FakeCall();
  const stream = new StepStream(call, { buildRequest, deadlineMs: 5000 });
  const step = stream.step([0]);
  call.finish();
  await assert.rejects(step, { codeName: 'UNKNOWN', message: /ended without a response/ });
});

test('the action count comes from the behaviour spec, not a constant', () => {
  const { behaviorSpecFromProto } = require('../lib/batches');
  const { stepRequest } = require('../lib/requests');
  const reset = loadProtocol().definition['swarmnav.v1.SimulatorService'].Reset;
  /** A ResetResponse's behaviour spec with these action names, through the wire and the client's decoding. */
  const specOf = (actionNames) => {
    const bytes = reset.responseSerialize({ behaviorSpec: { observation: { size: 1, fields: [] }, action: { actionNames } } });
    return behaviorSpecFromProto(reset.responseDeserialize(bytes).behaviorSpec);
  };
  const four = specOf(['navigate', 'stay', 'forward', 'backward']);
  assert.equal(four.actionCount, 4);
  assert.throws(() => stepRequest('s', [3, 4], undefined, 2, four.actionCount), {
    name: 'RangeError', message: 'actions[1]: 4 is not an action index in [0, 4)',
  });
  const eight = specOf(['a0', 'a1', 'a2', 'a3', 'a4', 'a5', 'a6', 'a7']);
  assert.equal(eight.actionCount, 8);
  const request = stepRequest('s', [6, 7], undefined, 2, eight.actionCount);
  assert.deepEqual(decodeTensor(request.actions.actions), new Int32Array([6, 7]));
  assert.throws(() => encodeActions([0], 1), { name: 'TypeError', message: /^actionCount:/ });
});
