'use strict';
/** Request objects built from the client's arguments, checked before anything is sent. */
const { encodeActions, encodeAgentIds, encodeVelocities } = require('./tensors');
const { messageFromPlain } = require('./config');

/** ResetOptions.observationDtype → wire DataType. */
const OBSERVATION_DTYPES = Object.freeze({
  float32: 'DATA_TYPE_FLOAT32',
  float16: 'DATA_TYPE_FLOAT16',
  uint8: 'DATA_TYPE_UINT8',
});

const RESET_OPTIONS = Object.freeze([
  'scenario', 'inlineScenario', 'agentCount', 'worldCount', 'seed', 'config', 'observationDtype', 'arenaSize',
]);

/**
 * @typedef {object} ResetOptions
 * @property {string} [scenario] A name from listScenarios(); "basic" unless inlineScenario is given.
 * @property {string} [inlineScenario] A scenario document (YAML or JSON text) instead of a name.
 * @property {number} [agentCount] N, agents per world; 0 (default) = the scenario's default.
 * @property {number} [worldCount] W, worlds stepped together (default 1).
 * @property {number} [seed] Fixes every random draw, in [0, 2**32) (default 0).
 * @property {Record<string, unknown>} [config] WorldConfig overrides, e.g.
 *   `{rayRange: 20, turnUnit: 'radians', rewards: {step: -0.0001}}`.
 * @property {'float32'|'float16'|'uint8'} [observationDtype] How observations travel
 *   (default float32); they are always decoded to Float32Array.
 * @property {number} [arenaSize] Side of the square arena; default the scenario's.
 */

/**
 * An integer option in [low, high].
 * @param {string} name
 * @param {unknown} value
 * @param {number} low
 * @param {number} high
 * @returns {number}
 */
function checkInteger(name, value, low, high) {
  if (typeof value !== 'number' || !Number.isInteger(value)) {
    throw new TypeError(`${name}: expected an integer, got ${JSON.stringify(value) ?? typeof value}`);
  }
  if (value < low || value > high) throw new RangeError(`${name}: must be in [${low}, ${high}], got ${value}`);
  return value;
}

/**
 * The ResetRequest for `options` (without session id).
 * @param {ResetOptions} options
 * @param {import('@grpc/proto-loader').PackageDefinition} definition
 * @returns {Record<string, unknown>}
 * @throws {TypeError|RangeError} Naming the option.
 */
function resetRequest(options, definition) {
  if (options === null || typeof options !== 'object') throw new TypeError('reset: expected an options object');
  for (const key of Object.keys(options)) {
    if (!RESET_OPTIONS.includes(key)) throw new TypeError(`${key}: unknown reset option (known: ${RESET_OPTIONS.join(', ')})`);
  }
  const {
    scenario, inlineScenario, agentCount = 0, worldCount = 1, seed = 0, config, observationDtype = 'float32', arenaSize,
  } = options;
  /** @type {Record<string, unknown>} */
  const request = {
    agentCount: checkInteger('agentCount', agentCount, 0, 2 ** 32 - 1),
    worldCount: checkInteger('worldCount', worldCount, 1, 2 ** 32 - 1),
    seed: checkInteger('seed', seed, 0, 2 ** 32 - 1),
  };
  if (scenario !== undefined && inlineScenario !== undefined) {
    throw new TypeError('scenario, inlineScenario: give one, not both');
  }
  if (inlineScenario !== undefined) {
    if (typeof inlineScenario !== 'string') throw new TypeError('inlineScenario: expected a string');
    request.inlineScenario = inlineScenario;
  } else {
    if (scenario !== undefined && typeof scenario !== 'string') throw new TypeError('scenario: expected a string');
    request.scenarioName = scenario ?? 'basic';
  }
  const dtype = OBSERVATION_DTYPES[/** @type {keyof OBSERVATION_DTYPES} */ (observationDtype)];
  if (dtype === undefined) {
    throw new RangeError(
      `observationDtype: expected one of ${Object.keys(OBSERVATION_DTYPES).join(', ')}, got ${JSON.stringify(observationDtype)}`,
    );
  }
  request.observationDtype = dtype;
  if (arenaSize !== undefined) {
    if (typeof arenaSize !== 'number') throw new TypeError('arenaSize: expected a number');
    if (!Number.isFinite(arenaSize) || arenaSize <= 0) {
      throw new RangeError(`arenaSize: must be a finite number > 0, got ${arenaSize}`);
    }
    request.arenaSize = arenaSize;
  }
  if (config !== undefined) request.config = messageFromPlain(definition, 'WorldConfig', config, 'config');
  return request;
}

/**
 * A StepRequest (= StreamStepsRequest) with `actions` for `count` agents.
 * @param {string} sessionId
 * @param {ArrayLike<number|bigint>|ArrayLike<ArrayLike<number>>} actions Integers in
 *   [0, actionCount), in the order of the last DecisionSteps, or of `agentIds` when given;
 *   in velocity mode (`continuousSize` 2) one (vx, vy) per agent (see encodeVelocities).
 * @param {ArrayLike<number|bigint>|undefined} agentIds The agents the actions are for.
 * @param {number} count Agents in the session.
 * @param {number} actionCount The session's action count (`BehaviorSpec.actionCount`).
 * @param {number} [continuousSize] `BehaviorSpec.continuousSize`: 0 (discrete), or 2 in
 *   velocity mode, where the request carries `velocities` instead of `actions`.
 * @returns {{sessionId: string, actions: {actions?: object, velocities?: object, agentIds?: object}}}
 * @throws {TypeError|RangeError} Naming `actions` or `agentIds`.
 */
function stepRequest(sessionId, actions, agentIds, count, actionCount, continuousSize = 0) {
  /** @type {{actions?: object, velocities?: object, agentIds?: object}} */
  const batch = continuousSize > 0
    ? { velocities: encodeVelocities(/** @type {ArrayLike<number>} */ (actions), count, continuousSize) }
    : { actions: encodeActions(/** @type {ArrayLike<number|bigint>} */ (actions), count, actionCount) };
  if (agentIds !== undefined) batch.agentIds = encodeAgentIds(agentIds, count);
  return { sessionId, actions: batch };
}

module.exports = { OBSERVATION_DTYPES, resetRequest, stepRequest };
