"""ML-Agents side channels: the framing of ``side_channel`` bytes and the channels we speak.

A side-channel blob is zero or more records back to back: 16 bytes of channel id (the
UUID in little-endian GUID layout, ``uuid.UUID.bytes_le``), an int32 payload length,
the payload. Payload primitives are little-endian: int32, float32, and strings as an
int32 byte length followed by ASCII bytes.

Channels (ids as mlagents_envs 0.28.0 defines them):

- EnvironmentParametersChannel (Python → env): ``key, FLOAT, value`` or
  ``key, SAMPLER, seed, type, ...`` (uniform min/max, gaussian mean/stddev,
  multi-range uniform list of (min, max) pairs); parsed into `FloatParameter` /
  `SamplerParameter`.
- EngineConfigurationChannel (Python → env): resolution, quality, time scale, frame
  rates: parsed for the log and otherwise ignored (the simulator has no frames).
- DefaultTrainingAnalyticsSideChannel (Python → env): a google.protobuf.Any with the
  trainer's versions: logged.
- StatsSideChannel (env → Python): ``key, float32 value, int32 aggregation``; written by
  `stats_records`.
"""

from __future__ import annotations

import math
import struct
import uuid
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

ENVIRONMENT_PARAMETERS = uuid.UUID("534c891e-810f-11ea-a9d0-822485860400")
ENGINE_CONFIGURATION = uuid.UUID("e951342c-4f7e-11ea-b238-784f4387d1f7")
TRAINING_ANALYTICS = uuid.UUID("b664a4a9-d86f-5a5f-95cb-e8353a7e8356")
STATS = uuid.UUID("a1d8f7b7-cec8-50f9-b78b-d3e165a78520")

# EnvironmentParametersChannel data types and sampler types.
_FLOAT, _SAMPLER = 0, 1
_UNIFORM, _GAUSSIAN, _MULTIRANGE_UNIFORM = 0, 1, 2
# EngineConfigurationChannel settings: name and the struct format of its values.
_ENGINE_SETTINGS = {
    0: ("screen_resolution", "<ii"),
    1: ("quality_level", "<i"),
    2: ("time_scale", "<f"),
    3: ("target_frame_rate", "<i"),
    4: ("capture_frame_rate", "<i"),
}
# StatsSideChannel aggregation methods.
AVERAGE, MOST_RECENT, SUM, HISTOGRAM = 0, 1, 2, 3


class SideChannelError(ValueError):
    """A side-channel record or payload is malformed."""


@dataclass(frozen=True)
class Record:
    channel: uuid.UUID
    payload: bytes


@dataclass(frozen=True)
class FloatParameter:
    key: str
    value: float

    def __str__(self) -> str:
        return f"{self.key} = {self.value:g}"


@dataclass(frozen=True)
class SamplerParameter:
    """A value drawn anew at each reset, from its own generator seeded by ``seed``."""

    key: str
    seed: int
    kind: str  # "uniform", "gaussian" or "multirange_uniform"
    arguments: tuple[float, ...]  # (min, max), (mean, stddev) or flattened (min, max) pairs

    def __str__(self) -> str:
        return f"{self.key} ~ {self.kind}{self.arguments} (seed {self.seed})"

    def draw(self, rng: np.random.Generator) -> float:
        if self.kind == "uniform":
            low, high = self.arguments
            return float(rng.uniform(low, high))
        if self.kind == "gaussian":
            mean, stddev = self.arguments
            return float(rng.normal(mean, stddev))
        pairs = np.asarray(self.arguments, dtype=np.float64).reshape(-1, 2)
        widths = pairs[:, 1] - pairs[:, 0]
        total = widths.sum()
        chosen = int(rng.choice(len(pairs), p=widths / total)) if total > 0 else int(rng.integers(len(pairs)))
        return float(rng.uniform(pairs[chosen, 0], pairs[chosen, 1]))


Parameter = FloatParameter | SamplerParameter


def split_records(data: bytes) -> list[Record]:
    """The records of one ``side_channel`` blob, in order."""
    records, offset = [], 0
    while offset < len(data):
        if len(data) - offset < 20:
            raise SideChannelError(f"side channel: {len(data) - offset} trailing bytes, a record needs 20")
        channel = uuid.UUID(bytes_le=bytes(data[offset : offset + 16]))
        (length,) = struct.unpack_from("<i", data, offset + 16)
        offset += 20
        if length < 0 or offset + length > len(data):
            raise SideChannelError(f"side channel {channel}: length {length} beyond the message")
        records.append(Record(channel, bytes(data[offset : offset + length])))
        offset += length
    return records


def join_records(records: Iterable[Record]) -> bytes:
    """One ``side_channel`` blob of ``records``."""
    return b"".join(r.channel.bytes_le + struct.pack("<i", len(r.payload)) + r.payload for r in records)


class _Reader:
    def __init__(self, payload: bytes, channel: str) -> None:
        self._data, self._offset, self._channel = payload, 0, channel

    def _unpack(self, fmt: str) -> tuple:
        size = struct.calcsize(fmt)
        if self._offset + size > len(self._data):
            raise SideChannelError(f"{self._channel}: message cut short at byte {self._offset}")
        values = struct.unpack_from(fmt, self._data, self._offset)
        self._offset += size
        return values

    def int32(self) -> int:
        return self._unpack("<i")[0]

    def float32(self) -> float:
        return self._unpack("<f")[0]

    def string(self) -> str:
        length = self.int32()
        if length < 0 or self._offset + length > len(self._data):
            raise SideChannelError(f"{self._channel}: string of {length} bytes beyond the message")
        raw = self._data[self._offset : self._offset + length]
        self._offset += length
        try:
            return raw.decode("ascii")
        except UnicodeDecodeError:
            raise SideChannelError(f"{self._channel}: string is not ASCII") from None

    def float_list(self) -> tuple[float, ...]:
        count = self.int32()
        if count < 0:
            raise SideChannelError(f"{self._channel}: negative list length {count}")
        return self._unpack(f"<{count}f")

    def values(self, fmt: str) -> tuple:
        return self._unpack(fmt)


def parse_environment_parameter(payload: bytes) -> Parameter:
    """One EnvironmentParametersChannel message."""
    reader = _Reader(payload, "EnvironmentParametersChannel")
    key = reader.string()
    data_type = reader.int32()
    if data_type == _FLOAT:
        return FloatParameter(key, _finite(reader.float32(), key))
    if data_type != _SAMPLER:
        raise SideChannelError(f"EnvironmentParametersChannel {key!r}: unknown data type {data_type}")
    seed, sampler = reader.int32(), reader.int32()
    if sampler == _UNIFORM:
        low, high = (_finite(v, key) for v in reader.values("<ff"))
        return SamplerParameter(key, seed, "uniform", (low, high))
    if sampler == _GAUSSIAN:
        mean, stddev = (_finite(v, key) for v in reader.values("<ff"))
        return SamplerParameter(key, seed, "gaussian", (mean, stddev))
    if sampler == _MULTIRANGE_UNIFORM:
        flat = tuple(_finite(v, key) for v in reader.float_list())
        if not flat or len(flat) % 2:
            raise SideChannelError(f"EnvironmentParametersChannel {key!r}: ranges need (min, max) pairs")
        return SamplerParameter(key, seed, "multirange_uniform", flat)
    raise SideChannelError(f"EnvironmentParametersChannel {key!r}: unknown sampler type {sampler}")


def parse_engine_configuration(payload: bytes) -> tuple[str, tuple]:
    """One EngineConfigurationChannel message: (setting name, values)."""
    reader = _Reader(payload, "EngineConfigurationChannel")
    kind = reader.int32()
    if kind not in _ENGINE_SETTINGS:
        raise SideChannelError(f"EngineConfigurationChannel: unknown setting {kind}")
    name, fmt = _ENGINE_SETTINGS[kind]
    return name, reader.values(fmt)


def stats_records(stats: Iterable[tuple[str, float, int]]) -> Iterator[Record]:
    """StatsSideChannel records of (key, value, aggregation) triples."""
    for key, value, aggregation in stats:
        raw = key.encode("ascii")
        payload = struct.pack("<i", len(raw)) + raw + struct.pack("<fi", value, aggregation)
        yield Record(STATS, payload)


def _finite(value: float, key: str) -> float:
    if not math.isfinite(value):
        raise SideChannelError(f"EnvironmentParametersChannel {key!r}: value {value} is not finite")
    return value
