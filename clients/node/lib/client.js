'use strict';
/** SwarmnavClient: one simulator session on a swarmnav server, over gRPC. */
const grpc = require('@grpc/grpc-js');
const { loadProtocol } = require('./proto');
const { SwarmnavError, errorFromRpc, status } = require('./errors');
const { batchFromProto, behaviorSpecFromProto, scenarioFromProto, serverSpecFromProto } = require('./batches');
const { resetRequest, stepRequest } = require('./requests');
const { StepStream } = require('./stream');
const { channelCredentials, resolveToken } = require('./credentials');

/**
 * @typedef {object} ClientOptions
 * @property {number} [deadlineMs] Deadline of each call, and of each streamed step, in
 *   milliseconds (default 10000; Infinity for none).
 * @property {string} [protoDir] Folder holding swarmnav/v1/*.proto (default: env
 *   SWARMNAV_PROTO_DIR, else the repository's proto/).
 * @property {Record<string, unknown>} [channelOptions] Extra grpc-js channel options.
 * @property {string} [token] The server's shared token, sent with every call as
 *   `authorization: Bearer <token>`.
 * @property {string} [tokenFile] A file holding the token instead (one line). With
 *   neither: env SWARMNAV_TOKEN_FILE, then env SWARMNAV_TOKEN, else no token.
 * @property {string} [tlsCa] Talk TLS, trusting the PEM CA certificate(s) in this file
 *   (default: plaintext).
 * @property {string} [tlsServerName] With tlsCa: the name the server's certificate must
 *   hold, when it is not the host of the address.
 */

/**
 * A session of W worlds × N agents. Create it with {@link SwarmnavClient#reset}, advance
 * it with {@link SwarmnavClient#step} (one unary Step call per step) or over a
 * {@link StepStream} from {@link SwarmnavClient#stream}, end it with
 * {@link SwarmnavClient#close}.
 *
 * Every rpc failure rejects with a {@link SwarmnavError}; arguments the client can see
 * are wrong reject with a TypeError or RangeError naming the argument, and nothing is
 * sent. A step before the first reset is refused by the client with a SwarmnavError
 * FAILED_PRECONDITION (the contract's code for it) without a call.
 */
class SwarmnavClient {
  /** @type {import('./proto').Protocol} */
  #protocol;
  /** @type {any} */
  #stub;
  /** @type {string[]} */
  #methods;
  #sessionId = '';
  /** @type {import('./batches').BehaviorSpec|null} */
  #behaviorSpec = null;
  #agentCount = 0;
  /** @type {Set<StepStream>} */
  #streams = new Set();
  /** @type {Promise<void>|null} */
  #closing = null;
  /** @type {string|null} Only here and in each call's metadata: never in a message. */
  #token = null;

  /**
   * @param {string} address "host:port" of the server.
   * @param {ClientOptions} [options]
   */
  constructor(
    address,
    { deadlineMs = 10000, protoDir, channelOptions = {}, token, tokenFile, tlsCa, tlsServerName } = {},
  ) {
    if (typeof address !== 'string' || address === '') throw new TypeError('address: expected "host:port"');
    if (typeof deadlineMs !== 'number' || !(deadlineMs > 0)) {
      throw new RangeError(`deadlineMs: must be a number > 0 (Infinity for none), got ${deadlineMs}`);
    }
    /** @type {string} */
    this.address = address;
    /** @type {number} */
    this.deadlineMs = deadlineMs;
    this.#token = resolveToken({ token, tokenFile });
    const tls = channelCredentials({ tlsCa, tlsServerName });
    /** @type {boolean} Whether the channel speaks TLS. */
    this.tls = tlsCa !== undefined;
    this.#protocol = loadProtocol(protoDir);
    this.#methods = Object.keys(this.#protocol.definition['swarmnav.v1.SimulatorService']);
    this.#stub = new this.#protocol.SimulatorService(address, tls.credentials, {
      'grpc.max_receive_message_length': -1,
      'grpc.max_send_message_length': -1,
      // A connection of its own, so clients spread over a multi-process server's processes.
      'grpc.use_local_subchannel_pool': 1,
      ...tls.channelOptions,
      ...channelOptions,
    });
  }

  /** The server's id of this client's session; '' before the first reset. */
  get sessionId() {
    return this.#sessionId;
  }

  /** Observation layout and action names of the session; null before the first reset. */
  get behaviorSpec() {
    return this.#behaviorSpec;
  }

  /** A = worlds × agents of the session: the number of actions each step takes. */
  get agentCount() {
    return this.#agentCount;
  }

  /**
   * GetSpec: versions, the default behaviour spec, scenario names, limits, default config.
   * @returns {Promise<import('./batches').ServerSpec>}
   */
  async spec() {
    const response = await this.call('GetSpec', {});
    return serverSpecFromProto(response, this.#protocol.definition);
  }

  /**
   * ListScenarios: every scenario the server knows, sorted by name.
   * @returns {Promise<import('./batches').ScenarioInfo[]>}
   */
  async listScenarios() {
    const response = await this.call('ListScenarios', {});
    return response.scenarios.map(scenarioFromProto);
  }

  /**
   * Create the session, or re-initialise it with these parameters; returns its first batch.
   * @param {import('./requests').ResetOptions} [options]
   * @returns {Promise<import('./batches').StepBatch>}
   */
  async reset(options = {}) {
    const request = resetRequest(options, this.#protocol.definition);
    request.sessionId = this.#sessionId;
    const response = await this.#sessionCall('Reset', request);
    const batch = batchFromProto(response.batch);
    this.#sessionId = response.sessionId;
    this.#behaviorSpec = behaviorSpecFromProto(response.behaviorSpec);
    this.#agentCount = batch.decisionSteps.agentIds.length;
    return batch;
  }

  /**
   * One unary Step: one action per agent, in agent-id order (or in the order of `agentIds`).
   * @param {ArrayLike<number|bigint>|ArrayLike<ArrayLike<number>>} actions Integers in
   *   [0, behaviorSpec.actionCount), 0 = navigate (a0); in velocity mode
   *   (`behaviorSpec.actionMode === 'velocity'`) one velocity (vx, vy) per agent in its own
   *   frame: 2A numbers row-major (a Float32Array, say) or A pairs.
   * @param {{agentIds?: ArrayLike<number|bigint>}} [options]
   * @returns {Promise<import('./batches').StepBatch>}
   */
  async step(actions, { agentIds } = {}) {
    this.#requireSession();
    const request = stepRequest(this.#sessionId, actions, agentIds, this.#agentCount, ...this.#actionSpace());
    const response = await this.#sessionCall('Step', request);
    return batchFromProto(response.batch);
  }

  /**
   * A StreamSteps stream for this session (see {@link StepStream}); `close()` it when done
   * (close() of the client closes it too). Requires a session.
   * @returns {StepStream}
   */
  stream() {
    this.#requireSession();
    const sessionId = this.#sessionId;
    const stream = new StepStream(this.#stub.StreamSteps(this.#metadata()), {
      deadlineMs: this.deadlineMs,
      buildRequest: (actions, agentIds) => stepRequest(sessionId, actions, agentIds, this.#agentCount, ...this.#actionSpace()),
    });
    this.#streams.add(stream);
    stream.finished.then(() => this.#streams.delete(stream));
    return stream;
  }

  /**
   * The low-level path: one unary rpc with a raw request object (proto-loader's camelCase
   * form, e.g. `{sessionId, actions: {actions: tensor}}`); resolves with the raw response.
   * Nothing is checked client side and the client's session state is not updated.
   * @param {'GetSpec'|'ListScenarios'|'Reset'|'Step'|'Close'} method
   * @param {object} request
   * @returns {Promise<any>}
   */
  call(method, request) {
    this.#checkOpen();
    if (!this.#methods.includes(method) || method === 'StreamSteps') {
      return Promise.reject(new TypeError(`method: expected a unary rpc of SimulatorService, got ${method}`));
    }
    return this.#unary(method, request);
  }

  /**
   * Close the open streams, end the session (Close rpc) and close the channel. Safe to
   * call again: later calls resolve once the first is done.
   * @returns {Promise<void>}
   */
  close() {
    if (this.#closing !== null) return this.#closing.catch(() => undefined);
    this.#closing = this.#shutDown();
    return this.#closing;
  }

  async #shutDown() {
    try {
      await Promise.all([...this.#streams].map((stream) => stream.close()));
      if (this.#sessionId !== '') {
        try {
          await this.#unary('Close', { sessionId: this.#sessionId });
        } catch (error) {
          if (!(error instanceof SwarmnavError && error.code === status.NOT_FOUND)) throw error;
          // already gone on the server (closed elsewhere or expired)
        }
      }
    } finally {
      this.#forgetSession();
      this.#streams.clear();
      // Not this.#stub.close(): grpc-js aliases the rpc Close as `close` on the stub.
      this.#stub.getChannel().close();
    }
  }

  /**
   * A call on the session; NOT_FOUND (closed or expired on the server) forgets it.
   * @param {string} method
   * @param {object} request
   */
  async #sessionCall(method, request) {
    this.#checkOpen();
    try {
      return await this.#unary(method, request);
    } catch (error) {
      if (error instanceof SwarmnavError && error.code === status.NOT_FOUND) this.#forgetSession();
      throw error;
    }
  }

  /**
   * @param {string} method
   * @param {object} request
   * @returns {Promise<any>}
   */
  #unary(method, request) {
    const deadline = Number.isFinite(this.deadlineMs) ? Date.now() + this.deadlineMs : Infinity;
    return new Promise((resolve, reject) => {
      const metadata = this.#metadata();
      this.#stub[method](request, metadata, { deadline }, (/** @type {any} */ error, /** @type {any} */ response) => {
        if (error) reject(errorFromRpc(error));
        else resolve(response);
      });
    });
  }

  /**
   * The session's action count and continuous size, from its behaviour spec (0 and 0
   * without a session).
   * @returns {[number, number]}
   */
  #actionSpace() {
    return [this.#behaviorSpec?.actionCount ?? 0, this.#behaviorSpec?.continuousSize ?? 0];
  }

  /** A fresh Metadata for one call: the token, when there is one. */
  #metadata() {
    const metadata = new grpc.Metadata();
    if (this.#token !== null) metadata.set('authorization', `Bearer ${this.#token}`);
    return metadata;
  }

  #checkOpen() {
    if (this.#closing !== null) throw new Error('this SwarmnavClient is closed');
  }

  #requireSession() {
    this.#checkOpen();
    if (this.#sessionId === '') {
      throw new SwarmnavError(
        status.FAILED_PRECONDITION,
        'session_id: no session; call reset() first (refused by the client, nothing was sent)',
      );
    }
  }

  #forgetSession() {
    this.#sessionId = '';
    this.#behaviorSpec = null;
    this.#agentCount = 0;
  }
}

module.exports = { SwarmnavClient };
