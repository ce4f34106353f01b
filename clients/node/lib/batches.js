'use strict';
/** Responses → plain objects: specs, scenarios and step batches with typed arrays. */
const { decodeTensor, TensorError } = require('./tensors');
const { plainFromMessage } = require('./config');

/** Observation dtypes by wire name, as ResetOptions.observationDtype names them. */
const OBSERVATION_DTYPE_NAMES = Object.freeze({
  DATA_TYPE_FLOAT32: 'float32',
  DATA_TYPE_FLOAT16: 'float16',
  DATA_TYPE_UINT8: 'uint8',
});

/**
 * @typedef {object} ObservationField A slice [offset, offset + size) of an observation.
 * @property {string} name e.g. "ray_distance".
 * @property {number} offset
 * @property {number} size
 * @property {number} low Smallest value an element can take.
 * @property {number} high Largest value an element can take.
 * @property {string} description
 */

/**
 * @typedef {object} BehaviorSpec Observation layout and action space of a session.
 * @property {ObservationField[]} observationFields In order; they tile [0, observationSize).
 * @property {number} observationSize Length of one observation vector.
 * @property {'float32'|'float16'|'uint8'} observationDtype The dtype observations travel in
 *   (decoded observations are always Float32Array).
 * @property {string[]} actionNames In index order: navigate (a0), stay, forward, ...;
 *   empty in velocity mode.
 * @property {number} actionCount How many actions there are (actionNames.length): an
 *   action is an integer in [0, actionCount). 0 in velocity mode.
 * @property {'discrete'|'velocity'} actionMode The session's `config.actionMode`.
 * @property {number} continuousSize Velocity mode: 2, one (vx, vy) per agent per step; 0
 *   in discrete mode.
 * @property {number} maxSpeed Velocity mode: the largest speed an agent moves at (v0,
 *   world units per step); a longer velocity is scaled down to it. 0 in discrete mode.
 * @property {string[]} continuousNames Velocity mode: ['vx', 'vy'].
 */

/**
 * @typedef {object} DecisionSteps Agents that must act now: every agent, in id order.
 * @property {Int32Array} agentIds [A]
 * @property {Float32Array} observations [A * obsSize], row-major.
 * @property {number} obsSize Length of one observation.
 * @property {Float32Array} rewards [A], reward since the agent's last decision.
 * @property {Uint8Array} actionMask [A * 6], 1 where the action may be chosen (all 1 in
 *   velocity mode).
 */

/**
 * @typedef {object} TerminalSteps Agents whose trial ended in the last step.
 * @property {Int32Array} agentIds [k]
 * @property {Float32Array} observations [k * obsSize], where each trial ended.
 * @property {number} obsSize
 * @property {Float32Array} rewards [k], including the arrival or collision term.
 * @property {string[]} outcomes [k], e.g. "OUTCOME_ARRIVED".
 * @property {boolean[]} interrupted [k], true where the trial timed out.
 */

/**
 * @typedef {object} TrialRecord One ended trial.
 * @property {number} agentId
 * @property {{x: number, y: number}} start
 * @property {{x: number, y: number}} goal
 * @property {number} shortestLength Navmesh shortest path, start to arrival circle.
 * @property {number} travelledDistance
 * @property {number} stepCount
 * @property {string} outcome e.g. "OUTCOME_COLLIDED_AGENT".
 */

/**
 * @typedef {object} StepBatch What one Reset or Step returns.
 * @property {DecisionSteps} decisionSteps
 * @property {TerminalSteps} terminalSteps
 * @property {TrialRecord[]} trials In TerminalSteps order.
 * @property {Int32Array} seenAgentCounts [A], distinct agents each agent's rays hit.
 * @property {number} stepIndex Steps since the session's last Reset.
 */

/**
 * Observations [rows, size] as a flat Float32Array and the row length.
 * @param {any} tensor
 * @param {string} field
 * @returns {{observations: Float32Array, obsSize: number}}
 */
function decodeObservations(tensor, field) {
  const observations = decodeTensor(tensor, field);
  if (!(observations instanceof Float32Array) || tensor.shape.length !== 2) {
    throw new TensorError(`${field}: expected a float [rows, size] tensor, got ${tensor.dtype} [${tensor.shape}]`);
  }
  return { observations, obsSize: tensor.shape[1] };
}

/**
 * @param {any} message A decoded swarmnav.v1.StepBatch.
 * @returns {StepBatch}
 */
function batchFromProto(message) {
  const decision = message.decisionSteps ?? {};
  const terminal = message.terminalSteps ?? {};
  return {
    decisionSteps: {
      agentIds: /** @type {Int32Array} */ (decodeTensor(decision.agentIds, 'decision_steps.agent_ids')),
      ...decodeObservations(decision.observations, 'decision_steps.observations'),
      rewards: /** @type {Float32Array} */ (decodeTensor(decision.rewards, 'decision_steps.rewards')),
      actionMask: /** @type {Uint8Array} */ (decodeTensor(decision.actionMask, 'decision_steps.action_mask')),
    },
    terminalSteps: {
      agentIds: /** @type {Int32Array} */ (decodeTensor(terminal.agentIds, 'terminal_steps.agent_ids')),
      ...decodeObservations(terminal.observations, 'terminal_steps.observations'),
      rewards: /** @type {Float32Array} */ (decodeTensor(terminal.rewards, 'terminal_steps.rewards')),
      outcomes: [...(terminal.outcomes ?? [])],
      interrupted: [...(terminal.interrupted ?? [])],
    },
    trials: (message.trials ?? []).map(trialFromProto),
    seenAgentCounts: /** @type {Int32Array} */ (decodeTensor(message.seenAgentCounts, 'seen_agent_counts')),
    stepIndex: message.stepIndex,
  };
}

/**
 * @param {any} record A decoded swarmnav.v1.TrialRecord.
 * @returns {TrialRecord}
 */
function trialFromProto(record) {
  return {
    agentId: record.agentId,
    start: { x: record.start?.x ?? 0, y: record.start?.y ?? 0 },
    goal: { x: record.goal?.x ?? 0, y: record.goal?.y ?? 0 },
    shortestLength: record.shortestLength,
    travelledDistance: record.travelledDistance,
    stepCount: record.stepCount,
    outcome: record.outcome,
  };
}

/**
 * @param {any} message A decoded swarmnav.v1.BehaviorSpec.
 * @returns {BehaviorSpec}
 */
function behaviorSpecFromProto(message) {
  const observation = message.observation;
  const actionNames = [...message.action.actionNames];
  return {
    observationFields: observation.fields.map((/** @type {any} */ f) => ({
      name: f.name,
      offset: f.offset,
      size: f.size,
      low: f.low,
      high: f.high,
      description: f.description,
    })),
    observationSize: observation.size,
    observationDtype: OBSERVATION_DTYPE_NAMES[/** @type {keyof OBSERVATION_DTYPE_NAMES} */ (observation.dtype)] ?? 'float32',
    actionNames,
    actionCount: actionNames.length,
    actionMode: message.action.continuousSize > 0 ? 'velocity' : 'discrete',
    continuousSize: message.action.continuousSize,
    maxSpeed: message.action.maxSpeed,
    continuousNames: [...message.action.continuousNames],
  };
}

/**
 * @typedef {object} Limits Server-wide limits; a request over one is refused RESOURCE_EXHAUSTED.
 * @property {number} maxSessions
 * @property {number} maxAgentsPerSession
 * @property {number} maxWorldsPerSession
 * @property {number} maxMessageBytes
 * @property {number} sessionIdleTimeoutSeconds
 */

/**
 * @typedef {object} ServerSpec What GetSpec returns.
 * @property {number} protocolVersion
 * @property {string} serverVersion
 * @property {BehaviorSpec} defaultBehaviorSpec Of a default session with float32 observations.
 * @property {string[]} scenarioNames
 * @property {Limits} limits
 * @property {Record<string, unknown>} defaultConfig The server's WorldConfig, every field
 *   set, in the form ResetOptions.config takes (`{rayRange: 20, turnUnit: 'degrees', ...}`).
 */

/**
 * @param {any} message A decoded swarmnav.v1.GetSpecResponse.
 * @param {import('@grpc/proto-loader').PackageDefinition} definition
 * @returns {ServerSpec}
 */
function serverSpecFromProto(message, definition) {
  const limits = message.limits;
  return {
    protocolVersion: message.protocolVersion,
    serverVersion: message.serverVersion,
    defaultBehaviorSpec: behaviorSpecFromProto(message.defaultBehaviorSpec),
    scenarioNames: [...message.scenarioNames],
    limits: {
      maxSessions: limits.maxSessions,
      maxAgentsPerSession: limits.maxAgentsPerSession,
      maxWorldsPerSession: limits.maxWorldsPerSession,
      maxMessageBytes: limits.maxMessageBytes,
      sessionIdleTimeoutSeconds: limits.sessionIdleTimeoutSeconds,
    },
    defaultConfig: plainFromMessage(definition, 'WorldConfig', message.defaultConfig ?? {}),
  };
}

/**
 * @typedef {object} ScenarioInfo A scenario the server knows.
 * @property {string} name
 * @property {string} description
 * @property {number} defaultAgentCount N per world.
 * @property {number} arenaSize Side of the square arena.
 * @property {string} definition The YAML document, a template for ResetOptions.inlineScenario.
 */

/**
 * @param {any} message A decoded swarmnav.v1.ScenarioInfo.
 * @returns {ScenarioInfo}
 */
function scenarioFromProto(message) {
  return {
    name: message.name,
    description: message.description,
    defaultAgentCount: message.defaultAgentCount,
    arenaSize: message.arenaSize,
    definition: message.definition,
  };
}

module.exports = { batchFromProto, behaviorSpecFromProto, scenarioFromProto, serverSpecFromProto };
