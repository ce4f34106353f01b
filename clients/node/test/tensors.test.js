'use strict';
const test = require('node:test');
const assert = require('node:assert/strict');
const { TensorError, decodeTensor, encodeActions, encodeAgentIds, halfToFloat } = require('..');

/** A Buffer whose byteOffset is `shift` (mod 8) holding `bytes`. */
function shiftedBuffer(bytes, shift) {
  const backing = Buffer.alloc(bytes.length + 8 + shift);
  const start = 8 - (backing.byteOffset % 8) + shift; // an offset ≡ shift (mod 8)
  const data = backing.subarray(start, start + bytes.length);
  Buffer.from(bytes.buffer, bytes.byteOffset, bytes.byteLength).copy(data);
  assert.equal(data.byteOffset % 8, shift);
  return data;
}

test('halfToFloat: normals, subnormals, zeros, infinities, NaN', () => {
  const cases = [
    [0x0000, 0], [0x3c00, 1], [0xc000, -2], [0x3555, 0.333251953125], [0x7bff, 65504],
    [0x0400, 2 ** -14], [0x0001, 2 ** -24], [0x03ff, 1023 * 2 ** -24], [0x8001, -(2 ** -24)],
    [0x7c00, Infinity], [0xfc00, -Infinity],
  ];
  for (const [bits, value] of cases) assert.equal(halfToFloat(bits), value, `0x${bits.toString(16)}`);
  assert.ok(Object.is(halfToFloat(0x8000), -0));
  for (const bits of [0x7e00, 0x7c01, 0xfe00, 0x7fff]) assert.ok(Number.isNaN(halfToFloat(bits)));
});

test('halfToFloat: every finite half is above the one before it and mirrored by its sign bit', () => {
  let previous = -1;
  for (let bits = 0; bits < 0x7c00; bits++) {
    const value = halfToFloat(bits);
    assert.ok(value > previous || (bits === 0 && value === 0), `0x${bits.toString(16)}`);
    assert.equal(halfToFloat(bits | 0x8000), -value);
    previous = value;
  }
});

test('decodeTensor: float32, int32, int64, int8, uint8, bool', () => {
  const floats = new Float32Array([1.5, -2, 3.25, 0]);
  const f = decodeTensor({ dtype: 'DATA_TYPE_FLOAT32', shape: [2, 2], data: Buffer.from(floats.buffer) });
  assert.ok(f instanceof Float32Array);
  assert.deepEqual(f, floats);
  const ints = new Int32Array([-1, 0, 2 ** 31 - 1]);
  assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_INT32', shape: [3], data: Buffer.from(ints.buffer) }), ints);
  const longs = new BigInt64Array([-5n, 2n ** 40n]);
  assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_INT64', shape: [2], data: Buffer.from(longs.buffer) }), longs);
  assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_INT8', shape: [2], data: Buffer.from([0xff, 0x7f]) }), new Int8Array([-1, 127]));
  const bytes = decodeTensor({ dtype: 'DATA_TYPE_UINT8', shape: [3], data: Buffer.from([0, 128, 255]) });
  assert.deepEqual(bytes, new Uint8Array([0, 128, 255]));
  assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_BOOL', shape: [1, 2], data: Buffer.from([1, 0]) }), new Uint8Array([1, 0]));
  assert.deepEqual(decodeTensor({ dtype: 5, shape: [1], data: Buffer.from(new Int32Array([7]).buffer) }), new Int32Array([7]));
  const scalar = decodeTensor({ dtype: 'DATA_TYPE_FLOAT32', shape: [], data: Buffer.from(new Float32Array([4]).buffer) });
  assert.deepEqual(scalar, new Float32Array([4]));
  const empty = decodeTensor({ dtype: 'DATA_TYPE_FLOAT32', shape: [0, 96], data: Buffer.alloc(0) });
  assert.equal(empty.length, 0);
});

test('decodeTensor: float16 decodes to Float32Array', () => {
  const halves = new Uint16Array([0x3c00, 0xc000, 0x0001, 0x7c00, 0x7e00, 0x8000]);
  const values = decodeTensor({ dtype: 'DATA_TYPE_FLOAT16', shape: [6], data: Buffer.from(halves.buffer) });
  assert.ok(values instanceof Float32Array);
  assert.deepEqual([...values.subarray(0, 4)], [1, -2, Math.fround(2 ** -24), Infinity]);
  assert.ok(Number.isNaN(values[4]));
  assert.ok(Object.is(values[5], -0));
});

test('decodeTensor: quantised uint8 is dequantised per index of the last axis', () => {
  const tensor = {
    dtype: 'DATA_TYPE_UINT8',
    shape: [2, 3],
    data: Buffer.from([0, 255, 10, 255, 0, 20]),
    scale: [1 / 255, 2 / 255, 0.5],
    offset: [0, -1, 10],
  };
  const values = decodeTensor(tensor, 'obs');
  assert.ok(values instanceof Float32Array);
  const expected = [0, 1, 15, 1, -1, 20].map(Math.fround);
  values.forEach((value, i) => assert.ok(Math.abs(value - expected[i]) < 1e-6, `${i}: ${value}`));
  assert.throws(() => decodeTensor({ ...tensor, scale: [1, 1] }, 'obs'), (error) => {
    assert.ok(error instanceof TensorError);
    assert.match(error.message, /^obs\.scale: expected 3 scales and offsets/);
    return true;
  });
  assert.throws(() => decodeTensor({ ...tensor, dtype: 'DATA_TYPE_INT8' }), /only DATA_TYPE_UINT8/);
});

test('decodeTensor: unaligned buffers are copied, aligned ones viewed in place', () => {
  const floats = new Float32Array([0.5, -1, 1e-30, 3]);
  for (const shift of [1, 2, 3]) {
    const data = shiftedBuffer(new Uint8Array(floats.buffer), shift);
    assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_FLOAT32', shape: [4], data }), floats);
  }
  const longs = new BigInt64Array([1n, -2n]);
  const unalignedLongs = shiftedBuffer(new Uint8Array(longs.buffer), 4);
  assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_INT64', shape: [2], data: unalignedLongs }), longs);
  const ints = new Int32Array([9, -9]);
  assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_INT32', shape: [2], data: shiftedBuffer(new Uint8Array(ints.buffer), 2) }), ints);
  const halves = shiftedBuffer(new Uint8Array(new Uint16Array([0x3c00, 0x4000]).buffer), 1);
  assert.deepEqual(decodeTensor({ dtype: 'DATA_TYPE_FLOAT16', shape: [2], data: halves }), new Float32Array([1, 2]));

  const aligned = shiftedBuffer(new Uint8Array(floats.buffer), 0);
  const view = decodeTensor({ dtype: 'DATA_TYPE_FLOAT32', shape: [4], data: aligned });
  assert.equal(view.buffer, aligned.buffer);
  assert.equal(view.byteOffset, aligned.byteOffset);
});

test('decodeTensor: a length that does not match the shape, an unknown dtype or no tensor throw TensorError', () => {
  assert.throws(
    () => decodeTensor({ dtype: 'DATA_TYPE_FLOAT32', shape: [2, 3], data: Buffer.alloc(20) }, 'decision_steps.observations'),
    (error) => {
      assert.ok(error instanceof TensorError);
      assert.equal(
        error.message,
        'decision_steps.observations.data: 20 bytes do not match shape [2, 3] of DATA_TYPE_FLOAT32 (24 bytes expected)',
      );
      return true;
    },
  );
  assert.throws(() => decodeTensor({ dtype: 'DATA_TYPE_INT64', shape: [1], data: Buffer.alloc(4) }), TensorError);
  assert.throws(() => decodeTensor({ dtype: 'DATA_TYPE_UNSPECIFIED', shape: [1], data: Buffer.alloc(4) }, 'x'), /^TensorError: x\.dtype/);
  assert.throws(() => decodeTensor({ dtype: 42, shape: [], data: Buffer.alloc(0) }), TensorError);
  assert.throws(() => decodeTensor(null, 'rewards'), /rewards: missing tensor/);
});

test('encodeActions: int32 tensor [A] from an array or typed array', () => {
  const tensor = encodeActions([0, 5, 2], 3, 6);
  assert.equal(tensor.dtype, 'DATA_TYPE_INT32');
  assert.deepEqual(tensor.shape, [3]);
  assert.deepEqual(decodeTensor(tensor), new Int32Array([0, 5, 2]));
  assert.deepEqual(decodeTensor(encodeActions(new Uint8Array([1, 4]), 2, 6)), new Int32Array([1, 4]));
  assert.deepEqual(decodeTensor(encodeActions(new BigInt64Array([3n]), 1, 6)), new Int32Array([3]));
  assert.deepEqual(decodeTensor(encodeActions(new Float64Array([2, 0]), 2, 6)), new Int32Array([2, 0]));
  assert.deepEqual(encodeActions([], 0, 6).shape, [0]);
});

test('encodeActions / encodeAgentIds: mistakes name the field', () => {
  assert.throws(() => encodeActions([0, 0], 3, 6), { name: 'RangeError', message: /^actions: expected 3 values.* got 2$/ });
  assert.throws(() => encodeActions([0, 6], 2, 6), { name: 'RangeError', message: 'actions[1]: 6 is not an action index in [0, 6)' });
  assert.throws(() => encodeActions([-1], 1, 6), { name: 'RangeError', message: /^actions\[0\]: -1/ });
  assert.throws(() => encodeActions([0.5], 1, 6), { name: 'TypeError', message: /^actions\[0\]: expected an action index/ });
  assert.throws(() => encodeActions([NaN], 1, 6), { name: 'TypeError', message: /^actions\[0\]/ });
  assert.throws(() => encodeActions(['1'], 1, 6), { name: 'TypeError', message: /^actions\[0\]/ });
  assert.throws(() => encodeActions('000', 3, 6), { name: 'TypeError', message: /^actions: expected an array/ });
  assert.throws(() => encodeActions(undefined, 1, 6), { name: 'TypeError', message: /^actions:/ });
  assert.throws(() => encodeAgentIds([0, -3], 2), { name: 'RangeError', message: /^agentIds\[1\]: -3 is not an agent id/ });
  assert.throws(() => encodeAgentIds([0], 2), { name: 'RangeError', message: /^agentIds: expected 2 values/ });
});
