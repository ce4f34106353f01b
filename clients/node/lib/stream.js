'use strict';
/** StepStream: steps over one StreamSteps call, answered one response per request, in order. */
const { SwarmnavError, errorFromRpc, status } = require('./errors');
const { batchFromProto } = require('./batches');

/**
 * @typedef {object} PendingStep A request written and not yet answered.
 * @property {(response: any) => void} resolve
 * @property {(error: Error) => void} reject
 * @property {NodeJS.Timeout|undefined} timer Its deadline.
 */

/**
 * Steps of one session over a StreamSteps call; made by {@link SwarmnavClient#stream}.
 *
 * `step()` writes a request at once and resolves with the response to it. Several steps
 * may be outstanding: responses are matched to requests first-in first-out, and each
 * one must come within the client's `deadlineMs` of its request being written, else the
 * stream is cancelled. A refused request (or a deadline) ends the stream: that step and
 * every later or outstanding one reject with the same SwarmnavError; the session stays
 * as it was, so a new stream (or unary steps) can go on.
 */
class StepStream {
  /** @type {import('@grpc/grpc-js').ClientDuplexStream<any, any>} */
  #call;
  /** @type {(actions: ArrayLike<number|bigint>, agentIds?: ArrayLike<number|bigint>) => object} */
  #buildRequest;
  #deadlineMs;
  /** @type {PendingStep[]} */
  #pending = [];
  /** @type {SwarmnavError|null} */
  #failure = null;
  #writable = true;
  /** @type {Promise<void>} */
  #finished;

  /**
   * @param {import('@grpc/grpc-js').ClientDuplexStream<any, any>} call A StreamSteps call.
   * @param {object} options
   * @param {(actions: ArrayLike<number|bigint>, agentIds?: ArrayLike<number|bigint>) => object} options.buildRequest
   *   Checks the arguments (throws TypeError/RangeError) and returns the request.
   * @param {number} options.deadlineMs Per step; Infinity for none.
   */
  constructor(call, { buildRequest, deadlineMs }) {
    this.#call = call;
    this.#buildRequest = buildRequest;
    this.#deadlineMs = deadlineMs;
    this.#finished = new Promise((resolve) => {
      call.on('status', () => resolve());
      call.on('close', () => resolve());
    });
    call.on('data', (response) => this.#answer(response));
    call.on('error', (error) => this.#fail(errorFromRpc(error)));
    call.on('end', () => this.#ended());
  }

  /** Resolves when the call is over (ended by both sides, failed or cancelled). */
  get finished() {
    return this.#finished;
  }

  /**
   * Send one action per agent; resolves with the batch that answers it.
   * @param {ArrayLike<number|bigint>} actions Integers in [0, actionCount), in agent-id order (or
   *   in the order of `agentIds`).
   * @param {{agentIds?: ArrayLike<number|bigint>}} [options]
   * @returns {Promise<import('./batches').StepBatch>}
   * @throws {TypeError|RangeError} Bad arguments (nothing is sent); SwarmnavError when the
   *   server refused this or an earlier step; Error once the stream is closed.
   */
  async step(actions, { agentIds } = {}) {
    if (this.#failure !== null) throw this.#failure;
    if (!this.#writable) throw new Error('step: this StepStream is closed');
    const request = this.#buildRequest(actions, agentIds);
    const response = await new Promise((resolve, reject) => {
      const timer = Number.isFinite(this.#deadlineMs)
        ? setTimeout(() => this.#abort(status.DEADLINE_EXCEEDED, `no StreamSteps response within ${this.#deadlineMs} ms`), this.#deadlineMs)
        : undefined;
      this.#pending.push({ resolve, reject, timer });
      this.#call.write(request);
    });
    return batchFromProto(response.batch);
  }

  /**
   * End the write side; resolves once the server has answered the outstanding steps and
   * ended the call (cancelled after `deadlineMs`). Safe to call twice.
   * @returns {Promise<void>}
   */
  close() {
    if (this.#writable) {
      this.#writable = false;
      if (this.#failure === null) this.#call.end();
      if (Number.isFinite(this.#deadlineMs)) {
        const timer = setTimeout(
          () => this.#abort(status.DEADLINE_EXCEEDED, `the StreamSteps stream did not end within ${this.#deadlineMs} ms`),
          this.#deadlineMs,
        );
        this.#finished.then(() => clearTimeout(timer));
      }
    }
    return this.#finished;
  }

  /** @param {any} response */
  #answer(response) {
    const step = this.#pending.shift();
    if (step === undefined) {
      this.#abort(status.INTERNAL, 'a StreamSteps response came for no request');
      return;
    }
    clearTimeout(step.timer);
    step.resolve(response);
  }

  /** The server ended the call normally: outstanding steps will get no answer. */
  #ended() {
    this.#writable = false;
    if (this.#pending.length > 0) {
      this.#fail(new SwarmnavError(status.UNKNOWN, 'the StreamSteps stream ended without a response'));
    }
  }

  /**
   * Fail the stream with `code` and cancel the call.
   * @param {number} code
   * @param {string} reason
   */
  #abort(code, reason) {
    this.#fail(new SwarmnavError(code, reason));
    this.#call.cancel();
  }

  /**
   * End the stream with `error` (the first one wins) and reject every outstanding step.
   * @param {SwarmnavError} error
   */
  #fail(error) {
    this.#failure ??= error;
    this.#writable = false;
    for (const step of this.#pending.splice(0)) {
      clearTimeout(step.timer);
      step.reject(this.#failure);
    }
  }
}

module.exports = { StepStream };
