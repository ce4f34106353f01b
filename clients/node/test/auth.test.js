'use strict';
/** Token and TLS options against a real server started with --token-file and --tls-cert. */
const { after, before, test } = require('node:test');
const assert = require('node:assert/strict');
const crypto = require('node:crypto');
const fs = require('node:fs');
const path = require('node:path');
const { SwarmnavClient, SwarmnavError } = require('..');
const { status } = require('@grpc/grpc-js');
const { startServer } = require('./helpers/server');
const { makeCerts } = require('./helpers/certs');
const { stepRequest } = require('../lib/requests');

const TEST_TIMEOUT = { timeout: 60_000 };
const TOKEN_A = crypto.randomBytes(32).toString('base64url');
const TOKEN_B = crypto.randomBytes(32).toString('base64url');
const WRONG = crypto.randomBytes(32).toString('base64url');
/** @type {import('./helpers/server').RunningServer} */
let server;
/** @type {import('./helpers/certs').Certs} */
let certs;
/** @type {SwarmnavClient[]} */
const clients = [];
/** @type {string} */
let tokenFileA;

/**
 * A client closed by the `after` hook. With tlsCa it checks the certificate for
 * "localhost" (a SAN of it): Node deprecates TLS server names that are IP addresses.
 * @param {import('../lib/client').ClientOptions} options
 */
function connect(options) {
  const name = options.tlsCa === undefined ? {} : { tlsServerName: 'localhost' };
  const client = new SwarmnavClient(server.address, { deadlineMs: 30_000, ...name, ...options });
  clients.push(client);
  return client;
}

/** @param {string} name @param {string} text */
function writeSecret(name, text) {
  const file = path.join(certs.dir, name);
  fs.writeFileSync(file, text, { mode: 0o600 });
  return file;
}

/** @param {Promise<unknown>} promise @param {number} code */
async function rejectsWith(promise, code) {
  const error = await promise.then(
    () => assert.fail('expected a rejection'),
    (e) => e,
  );
  assert.ok(error instanceof SwarmnavError, String(error));
  assert.equal(error.code, code, error.message);
  for (const token of [TOKEN_A, TOKEN_B, WRONG]) assert.ok(!error.message.includes(token));
  return error;
}

before(async () => {
  certs = makeCerts();
  const tokens = writeSecret('tokens', `# two clients\n${TOKEN_A}\n${TOKEN_B}\n`);
  tokenFileA = writeSecret('token-a', `${TOKEN_A}\n`);
  server = await startServer({ args: ['--token-file', tokens, '--tls-cert', certs.cert, '--tls-key', certs.key] });
});

after(async () => {
  await Promise.all(clients.map((client) => client.close().catch(() => undefined)));
  if (server) assert.equal(await server.stop(), 0);
  if (certs) fs.rmSync(certs.dir, { recursive: true, force: true });
});

test('a session over TLS with the token: reset, unary steps, streamed steps', TEST_TIMEOUT, async () => {
  const client = connect({ token: TOKEN_A, tlsCa: certs.ca });
  assert.ok((await client.spec()).scenarioNames.includes('basic'));
  const first = await client.reset({ scenario: 'basic', agentCount: 3, worldCount: 2, seed: 1 });
  assert.equal(first.decisionSteps.agentIds.length, 6);
  const actions = new Int32Array(6);
  let batch = await client.step(actions);
  const stream = client.stream();
  for (let i = 0; i < 3; i++) batch = await stream.step(actions);
  await stream.close();
  assert.equal(batch.stepIndex, 4);
  await client.close();
  assert.ok(!JSON.stringify(client).includes(TOKEN_A));
});

test('no token, a wrong one: UNAUTHENTICATED, and the message holds no token', TEST_TIMEOUT, async () => {
  const missing = await rejectsWith(connect({ tlsCa: certs.ca }).spec(), status.UNAUTHENTICATED);
  assert.match(missing.details, /requires a token/);
  const wrong = await rejectsWith(connect({ token: WRONG, tlsCa: certs.ca }).reset({ agentCount: 2 }), status.UNAUTHENTICATED);
  assert.match(wrong.details, /not accepted/);
});

test('tokenFile, and the env fallback SWARMNAV_TOKEN_FILE before SWARMNAV_TOKEN', TEST_TIMEOUT, async () => {
  await connect({ tokenFile: tokenFileA, tlsCa: certs.ca, tlsServerName: 'localhost' }).reset({ agentCount: 2 });
  const saved = { file: process.env.SWARMNAV_TOKEN_FILE, token: process.env.SWARMNAV_TOKEN };
  try {
    process.env.SWARMNAV_TOKEN_FILE = tokenFileA;
    process.env.SWARMNAV_TOKEN = WRONG;
    await connect({ tlsCa: certs.ca }).reset({ agentCount: 2 });
    delete process.env.SWARMNAV_TOKEN_FILE;
    process.env.SWARMNAV_TOKEN = TOKEN_B;
    await connect({ tlsCa: certs.ca }).reset({ agentCount: 2 });
  } finally {
    for (const [name, value] of [['SWARMNAV_TOKEN_FILE', saved.file], ['SWARMNAV_TOKEN', saved.token]]) {
      if (value === undefined) delete process.env[name];
      else process.env[name] = value;
    }
  }
});

test('a session is NOT_FOUND for another token, and for a made-up id', TEST_TIMEOUT, async () => {
  const owner = connect({ token: TOKEN_A, tlsCa: certs.ca });
  await owner.reset({ agentCount: 2, seed: 5 });
  assert.match(owner.sessionId, /^[0-9a-f]{32}$/);
  const other = connect({ token: TOKEN_B, tlsCa: certs.ca });
  const zeros = new Int32Array(2);
  await rejectsWith(other.call('Step', stepRequest(owner.sessionId, zeros, undefined, 2, 6)), status.NOT_FOUND);
  await rejectsWith(other.call('Close', { sessionId: owner.sessionId }), status.NOT_FOUND);
  const madeUp = crypto.randomBytes(16).toString('hex');
  await rejectsWith(owner.call('Step', stepRequest(madeUp, zeros, undefined, 2, 6)), status.NOT_FOUND);
  const batch = await owner.step(new Int32Array(2)); // untouched
  assert.equal(batch.stepIndex, 1);
});

test('without TLS, or with the wrong CA: UNAVAILABLE', TEST_TIMEOUT, async () => {
  await rejectsWith(connect({ token: TOKEN_A, deadlineMs: 5000 }).spec(), status.UNAVAILABLE);
  const wrongCa = await rejectsWith(connect({ token: TOKEN_A, tlsCa: certs.otherCa, deadlineMs: 5000 }).spec(), status.UNAVAILABLE);
  assert.match(wrongCa.details, /certificate/i);
});

test('bad options are refused before anything is sent, naming no token', () => {
  assert.throws(() => new SwarmnavClient('127.0.0.1:1', { token: TOKEN_A, tokenFile: tokenFileA }), /give one, not both/);
  assert.throws(() => new SwarmnavClient('127.0.0.1:1', { token: 'short' }), /16 to 1024 characters/);
  const spaced = `${TOKEN_A.slice(0, 10)} ${TOKEN_A.slice(10)}`;
  assert.throws(
    () => new SwarmnavClient('127.0.0.1:1', { token: spaced }),
    (error) => /only A-Z/.test(error.message) && !error.message.includes(TOKEN_A.slice(10)),
  );
  assert.throws(() => new SwarmnavClient('127.0.0.1:1', { tokenFile: path.join(certs.dir, 'none') }), /cannot read it/);
  const two = writeSecret('two', `${TOKEN_A}\n${TOKEN_B}\n`);
  assert.throws(() => new SwarmnavClient('127.0.0.1:1', { tokenFile: two }), /holds 2 tokens/);
  assert.throws(() => new SwarmnavClient('127.0.0.1:1', { tlsServerName: 'localhost' }), /needs tlsCa/);
  assert.throws(() => new SwarmnavClient('127.0.0.1:1', { tlsCa: certs.key }), /no PEM/);
});
