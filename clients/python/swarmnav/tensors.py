"""numpy ⇄ `swarmnav.v1.Tensor` conversion, shared by the client and the server.

A Tensor is ``dtype + shape + little-endian row-major bytes``; quantised uint8 tensors
also carry a scale and an offset per index of the last axis.
"""

from __future__ import annotations

import numpy as np

from .v1 import tensor_pb2

DataType = tensor_pb2.DataType

NUMPY_DTYPES: dict[int, np.dtype] = {
    DataType.DATA_TYPE_FLOAT32: np.dtype("<f4"),
    DataType.DATA_TYPE_FLOAT16: np.dtype("<f2"),
    DataType.DATA_TYPE_UINT8: np.dtype("u1"),
    DataType.DATA_TYPE_INT8: np.dtype("i1"),
    DataType.DATA_TYPE_INT32: np.dtype("<i4"),
    DataType.DATA_TYPE_INT64: np.dtype("<i8"),
    DataType.DATA_TYPE_BOOL: np.dtype("?"),
}
WIRE_TYPES: dict[np.dtype, int] = {dt.newbyteorder("="): code for code, dt in NUMPY_DTYPES.items()}

MAX_TENSOR_ELEMENTS = 1 << 28


class TensorError(ValueError):
    """A Tensor message does not describe a valid array; the message names the field."""


def to_tensor(array: np.ndarray) -> tensor_pb2.Tensor:
    """Encode ``array`` (any supported dtype) as a Tensor, little-endian."""
    array = np.asarray(array)
    code = WIRE_TYPES.get(array.dtype.newbyteorder("="))
    if code is None:
        raise TensorError(f"dtype {array.dtype} has no wire type")
    wire = NUMPY_DTYPES[code]
    return tensor_pb2.Tensor(
        dtype=code, shape=array.shape, data=np.ascontiguousarray(array, dtype=wire).tobytes()
    )


def quantize(values: np.ndarray, low: np.ndarray, high: np.ndarray) -> tensor_pb2.Tensor:
    """uint8 Tensor of ``values`` (last axis j spans [low[j], high[j]]), round to nearest."""
    span = np.where(high > low, high - low, 1.0).astype(np.float32)
    scale = span / 255.0
    stored = np.rint((np.clip(values, low, high) - low) / scale)
    tensor = to_tensor(stored.astype(np.uint8))
    tensor.scale.extend(scale.tolist())
    tensor.offset.extend(np.asarray(low, dtype=np.float32).tolist())
    return tensor


def from_tensor(tensor: tensor_pb2.Tensor, field: str = "tensor") -> np.ndarray:
    """Decode a Tensor into a (read-only) numpy array; quantised ones into float32.

    Raises:
        TensorError: unknown dtype, or data whose length does not match the shape.
    """
    dtype = NUMPY_DTYPES.get(tensor.dtype)
    if dtype is None:
        raise TensorError(f"{field}.dtype: unsupported data type {tensor.dtype}")
    shape = tuple(tensor.shape)
    count = 1
    for extent in shape:
        count *= extent
    if count > MAX_TENSOR_ELEMENTS:
        raise TensorError(f"{field}.shape: {shape} has too many elements")
    if len(tensor.data) != count * dtype.itemsize:
        raise TensorError(
            f"{field}.data: {len(tensor.data)} bytes do not match shape {shape} of {dtype.name} "
            f"({count * dtype.itemsize} bytes expected)"
        )
    array = np.frombuffer(tensor.data, dtype=dtype).reshape(shape)
    if tensor.scale or tensor.offset:
        width = shape[-1] if shape else 1
        if len(tensor.scale) != width or len(tensor.offset) != width:
            raise TensorError(f"{field}.scale: expected {width} scales and offsets")
        scale = np.asarray(tensor.scale, dtype=np.float32)
        offset = np.asarray(tensor.offset, dtype=np.float32)
        return offset + scale * array.astype(np.float32)
    return array
