'use strict';
/**
 * swarmnav.v1.Tensor ⇄ typed arrays. A Tensor is a dtype, a shape and the elements as
 * little-endian row-major bytes; quantised uint8 tensors also carry one scale and one
 * offset per index of the last axis (real = offset[j] + scale[j] * stored).
 */
const os = require('node:os');

if (os.endianness() !== 'LE') {
  throw new Error('swarmnav-client reads tensors as native typed arrays: it needs a little-endian host');
}

/** Wire dtype names in enum order: DATA_TYPES[2] = "DATA_TYPE_FLOAT16". */
const DATA_TYPES = Object.freeze([
  'DATA_TYPE_UNSPECIFIED',
  'DATA_TYPE_FLOAT32',
  'DATA_TYPE_FLOAT16',
  'DATA_TYPE_UINT8',
  'DATA_TYPE_INT8',
  'DATA_TYPE_INT32',
  'DATA_TYPE_INT64',
  'DATA_TYPE_BOOL',
]);

/** Element size and the typed array that views the stored elements, by wire dtype. */
const ELEMENTS = Object.freeze({
  DATA_TYPE_FLOAT32: { size: 4, View: Float32Array },
  DATA_TYPE_FLOAT16: { size: 2, View: Uint16Array }, // decoded to Float32Array
  DATA_TYPE_UINT8: { size: 1, View: Uint8Array },
  DATA_TYPE_INT8: { size: 1, View: Int8Array },
  DATA_TYPE_INT32: { size: 4, View: Int32Array },
  DATA_TYPE_INT64: { size: 8, View: BigInt64Array },
  DATA_TYPE_BOOL: { size: 1, View: Uint8Array },
});

/** A Tensor message that does not describe a valid array; the message names the field. */
class TensorError extends Error {
  /** @param {string} message */
  constructor(message) {
    super(message);
    this.name = 'TensorError';
  }
}

/**
 * @typedef {object} TensorMessage
 * @property {string|number} dtype A DataType name ("DATA_TYPE_FLOAT32") or number.
 * @property {number[]} shape Extent of each axis, outermost first.
 * @property {Uint8Array} data The elements, little-endian, row-major.
 * @property {number[]} [scale] Quantised uint8 only: one per index of the last axis.
 * @property {number[]} [offset] Quantised uint8 only: one per index of the last axis.
 */

/**
 * The value of an IEEE 754 binary16 number given by its 16 bits.
 * @param {number} bits
 * @returns {number}
 */
function halfToFloat(bits) {
  const sign = bits & 0x8000 ? -1 : 1;
  const exponent = (bits >> 10) & 0x1f;
  const fraction = bits & 0x3ff;
  if (exponent === 0) return sign * fraction * 2 ** -24; // zero and subnormals
  if (exponent === 0x1f) return fraction === 0 ? sign * Infinity : NaN;
  return sign * (1024 + fraction) * 2 ** (exponent - 25);
}

/**
 * Float32Array of the binary16 values in `halves`.
 * @param {Uint16Array} halves
 * @returns {Float32Array}
 */
function halvesToFloat32(halves) {
  const values = new Float32Array(halves.length);
  for (let i = 0; i < halves.length; i++) values[i] = halfToFloat(halves[i]);
  return values;
}

/**
 * Decode a Tensor message into a flat typed array (row-major; the shape is the message's).
 *
 * float32 → Float32Array; float16 → Float32Array; uint8 with scale/offset → Float32Array
 * of the real values; uint8 → Uint8Array; int8 → Int8Array; int32 → Int32Array;
 * int64 → BigInt64Array; bool → Uint8Array of 0/1. The array views the message's bytes
 * when they are aligned to the element size, and a copy of them otherwise.
 *
 * @param {TensorMessage} tensor
 * @param {string} [field] Name used in error messages, e.g. "decision_steps.observations".
 * @returns {Float32Array|Uint8Array|Int8Array|Int32Array|BigInt64Array}
 * @throws {TensorError} Missing tensor, unknown dtype, or data whose length does not match the shape.
 */
function decodeTensor(tensor, field = 'tensor') {
  if (tensor == null) throw new TensorError(`${field}: missing tensor`);
  const dtype = typeof tensor.dtype === 'number' ? DATA_TYPES[tensor.dtype] : tensor.dtype;
  const element = ELEMENTS[dtype];
  if (element === undefined) {
    throw new TensorError(`${field}.dtype: unsupported data type ${String(tensor.dtype)}`);
  }
  const shape = tensor.shape ?? [];
  const count = shape.reduce((product, extent) => product * extent, 1);
  const data = tensor.data ?? new Uint8Array(0);
  if (data.byteLength !== count * element.size) {
    throw new TensorError(
      `${field}.data: ${data.byteLength} bytes do not match shape [${shape.join(', ')}] of ` +
        `${dtype} (${count * element.size} bytes expected)`,
    );
  }
  const stored = data.byteOffset % element.size === 0
    ? new element.View(data.buffer, data.byteOffset, count)
    : new element.View(data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength));
  if (dtype === 'DATA_TYPE_FLOAT16') return halvesToFloat32(/** @type {Uint16Array} */ (stored));
  const scale = tensor.scale ?? [];
  const offset = tensor.offset ?? [];
  if (scale.length === 0 && offset.length === 0) return stored;
  if (dtype !== 'DATA_TYPE_UINT8') {
    throw new TensorError(`${field}.scale: only DATA_TYPE_UINT8 tensors are quantised, not ${dtype}`);
  }
  const width = shape.length > 0 ? shape[shape.length - 1] : 1;
  if (scale.length !== width || offset.length !== width) {
    throw new TensorError(
      `${field}.scale: expected ${width} scales and offsets, got ${scale.length} and ${offset.length}`,
    );
  }
  return dequantize(/** @type {Uint8Array} */ (stored), scale, offset);
}

/**
 * Float32Array of offset[j] + scale[j] * stored[i], j = i mod scale.length.
 * @param {Uint8Array} stored
 * @param {number[]} scale
 * @param {number[]} offset
 * @returns {Float32Array}
 */
function dequantize(stored, scale, offset) {
  const values = new Float32Array(stored.length);
  const width = scale.length;
  for (let i = 0; i < stored.length; i++) {
    const j = i % width;
    values[i] = offset[j] + scale[j] * stored[i];
  }
  return values;
}

/**
 * A short description of `value` for error messages.
 * @param {unknown} value
 * @returns {string}
 */
function describe(value) {
  if (value === null) return 'null';
  if (Array.isArray(value)) return 'an array';
  if (ArrayBuffer.isView(value)) return `a ${value.constructor.name}`;
  if (typeof value === 'bigint') return `${value}n`;
  return typeof value === 'object' ? `a ${value.constructor?.name ?? 'object'}` : JSON.stringify(value) ?? String(value);
}

/**
 * Check that `values` is an array or typed array of `count` integers in [low, high).
 * @param {string} field Name in error messages ("actions").
 * @param {unknown} values
 * @param {number} count
 * @param {number} low
 * @param {number} high
 * @param {string} what What one element is, for messages ("an action index").
 * @returns {Int32Array}
 * @throws {TypeError} Not an array, or an element that is not an integer.
 * @throws {RangeError} The wrong length, or an element outside [low, high).
 */
function checkIntegers(field, values, count, low, high, what) {
  if (!Array.isArray(values) && !(ArrayBuffer.isView(values) && !(values instanceof DataView))) {
    throw new TypeError(`${field}: expected an array or typed array of integers, got ${describe(values)}`);
  }
  const list = /** @type {ArrayLike<unknown>} */ (values);
  if (list.length !== count) {
    throw new RangeError(
      `${field}: expected ${count} values, one per agent of the last DecisionSteps, got ${list.length}`,
    );
  }
  const checked = new Int32Array(count);
  for (let i = 0; i < count; i++) {
    const raw = list[i];
    const value = typeof raw === 'bigint' ? Number(raw) : raw;
    if (typeof value !== 'number' || !Number.isInteger(value)) {
      throw new TypeError(`${field}[${i}]: expected ${what} (an integer), got ${describe(raw)}`);
    }
    if (value < low || value >= high) {
      throw new RangeError(`${field}[${i}]: ${value} is not ${what} in [${low}, ${high})`);
    }
    checked[i] = value;
  }
  return checked;
}

/**
 * The int32 Tensor [values.length] of `values`.
 * @param {Int32Array} values
 * @returns {TensorMessage}
 */
function int32Tensor(values) {
  return {
    dtype: 'DATA_TYPE_INT32',
    shape: [values.length],
    data: Buffer.from(values.buffer, values.byteOffset, values.byteLength),
  };
}

/**
 * The Tensor of one action per agent, checked before anything is sent.
 * @param {ArrayLike<number|bigint>} actions Integers in [0, actionCount), one per agent.
 * @param {number} count How many agents must act (A of the last DecisionSteps).
 * @param {number} actionCount The behaviour spec's action count (`BehaviorSpec.actionCount`).
 * @returns {TensorMessage} DATA_TYPE_INT32, shape [count].
 * @throws {TypeError|RangeError} Naming `actions` (or `actions[i]`).
 */
function encodeActions(actions, count, actionCount) {
  if (!Number.isInteger(actionCount) || actionCount < 1) {
    throw new TypeError(`actionCount: expected the behaviour spec's action count (an integer >= 1), got ${actionCount}`);
  }
  return int32Tensor(checkIntegers('actions', actions, count, 0, actionCount, 'an action index'));
}

/**
 * The float32 Tensor [count, size] of one velocity (vx, vy) per agent (velocity mode),
 * checked before anything is sent.
 * @param {ArrayLike<number>|ArrayLike<ArrayLike<number>>} velocities count * size finite
 *   numbers, row-major (vx0, vy0, vx1, ...: a Float32Array, say), or count pairs.
 * @param {number} count How many agents must act (A of the last DecisionSteps).
 * @param {number} [size] Values per agent (`BehaviorSpec.continuousSize`, 2).
 * @returns {TensorMessage} DATA_TYPE_FLOAT32, shape [count, size].
 * @throws {TypeError|RangeError} Naming `actions` (or `actions[i]`, i the agent's row).
 */
function encodeVelocities(velocities, count, size = 2) {
  if (!Array.isArray(velocities) && !(ArrayBuffer.isView(velocities) && !(velocities instanceof DataView))) {
    throw new TypeError(`actions: expected velocities, an array or typed array of numbers, got ${describe(velocities)}`);
  }
  const rows = /** @type {ArrayLike<unknown>} */ (velocities);
  const paired = rows.length === count && count > 0 && Array.isArray(rows[0]);
  const flat = paired ? rows.length * size : rows.length;
  if (flat !== count * size || (!paired && Array.isArray(rows[0]))) {
    throw new RangeError(
      `actions: expected ${count * size} numbers (${count} agents x ${size}, row-major) or ${count} pairs, ` +
        `one velocity per agent of the last DecisionSteps, got ${rows.length}${paired ? ' pairs' : ''}`,
    );
  }
  const values = new Float32Array(count * size);
  for (let i = 0; i < count; i++) {
    const row = paired ? /** @type {ArrayLike<unknown>} */ (rows[i]) : null;
    if (paired && (row == null || row.length !== size)) {
      throw new RangeError(`actions[${i}]: expected ${size} numbers, got ${describe(row)}`);
    }
    for (let j = 0; j < size; j++) {
      const value = paired ? /** @type {ArrayLike<unknown>} */ (row)[j] : rows[i * size + j];
      if (typeof value !== 'number') {
        throw new TypeError(`actions[${i}]: expected a velocity of numbers, got ${describe(value)}`);
      }
      if (!Number.isFinite(value)) throw new RangeError(`actions[${i}]: ${value} is not finite`);
      values[i * size + j] = value;
    }
  }
  return {
    dtype: 'DATA_TYPE_FLOAT32',
    shape: [count, size],
    data: Buffer.from(values.buffer, values.byteOffset, values.byteLength),
  };
}

/**
 * The Tensor of the agent ids the actions are for (in any order; the server checks they
 * are exactly the ids of the last DecisionSteps).
 * @param {ArrayLike<number|bigint>} agentIds Non-negative int32 ids.
 * @param {number} count
 * @returns {TensorMessage} DATA_TYPE_INT32, shape [count].
 * @throws {TypeError|RangeError} Naming `agentIds`.
 */
function encodeAgentIds(agentIds, count) {
  return int32Tensor(checkIntegers('agentIds', agentIds, count, 0, 2 ** 31, 'an agent id'));
}

module.exports = {
  DATA_TYPES,
  TensorError,
  decodeTensor,
  encodeActions,
  encodeAgentIds,
  encodeVelocities,
  halfToFloat,
};
