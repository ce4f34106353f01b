from swarmnav.v1 import tensor_pb2 as _tensor_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Outcome(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    OUTCOME_UNSPECIFIED: _ClassVar[Outcome]
    OUTCOME_ARRIVED: _ClassVar[Outcome]
    OUTCOME_COLLIDED_AGENT: _ClassVar[Outcome]
    OUTCOME_COLLIDED_STATIC: _ClassVar[Outcome]
    OUTCOME_TIMEOUT: _ClassVar[Outcome]

class A0Mode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    A0_MODE_UNSPECIFIED: _ClassVar[A0Mode]
    A0_MODE_PATH: _ClassVar[A0Mode]
    A0_MODE_ORCA: _ClassVar[A0Mode]

class TurnUnit(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    TURN_UNIT_UNSPECIFIED: _ClassVar[TurnUnit]
    TURN_UNIT_DEGREES: _ClassVar[TurnUnit]
    TURN_UNIT_RADIANS: _ClassVar[TurnUnit]

class ObservationPreset(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    OBSERVATION_PRESET_UNSPECIFIED: _ClassVar[ObservationPreset]
    OBSERVATION_PRESET_DEFAULT: _ClassVar[ObservationPreset]
    OBSERVATION_PRESET_PAPER: _ClassVar[ObservationPreset]

class ActionMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ACTION_MODE_UNSPECIFIED: _ClassVar[ActionMode]
    ACTION_MODE_DISCRETE: _ClassVar[ActionMode]
    ACTION_MODE_VELOCITY: _ClassVar[ActionMode]
OUTCOME_UNSPECIFIED: Outcome
OUTCOME_ARRIVED: Outcome
OUTCOME_COLLIDED_AGENT: Outcome
OUTCOME_COLLIDED_STATIC: Outcome
OUTCOME_TIMEOUT: Outcome
A0_MODE_UNSPECIFIED: A0Mode
A0_MODE_PATH: A0Mode
A0_MODE_ORCA: A0Mode
TURN_UNIT_UNSPECIFIED: TurnUnit
TURN_UNIT_DEGREES: TurnUnit
TURN_UNIT_RADIANS: TurnUnit
OBSERVATION_PRESET_UNSPECIFIED: ObservationPreset
OBSERVATION_PRESET_DEFAULT: ObservationPreset
OBSERVATION_PRESET_PAPER: ObservationPreset
ACTION_MODE_UNSPECIFIED: ActionMode
ACTION_MODE_DISCRETE: ActionMode
ACTION_MODE_VELOCITY: ActionMode

class RewardConfig(_message.Message):
    __slots__ = ("navigation", "collision", "arrival", "step", "crowding")
    NAVIGATION_FIELD_NUMBER: _ClassVar[int]
    COLLISION_FIELD_NUMBER: _ClassVar[int]
    ARRIVAL_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    CROWDING_FIELD_NUMBER: _ClassVar[int]
    navigation: float
    collision: float
    arrival: float
    step: float
    crowding: float
    def __init__(self, navigation: _Optional[float] = ..., collision: _Optional[float] = ..., arrival: _Optional[float] = ..., step: _Optional[float] = ..., crowding: _Optional[float] = ...) -> None: ...

class WorldConfig(_message.Message):
    __slots__ = ("agent_radius", "speed", "turn_rate", "turn_unit", "max_trial_steps", "safe_distance", "arrival_radius", "ray_count", "ray_range", "observation", "mask_a0", "nav_margin", "min_trip_length", "rewards", "mask_blocked_moves", "mask_contact_moves", "action_mode", "a0_mode")
    AGENT_RADIUS_FIELD_NUMBER: _ClassVar[int]
    SPEED_FIELD_NUMBER: _ClassVar[int]
    TURN_RATE_FIELD_NUMBER: _ClassVar[int]
    TURN_UNIT_FIELD_NUMBER: _ClassVar[int]
    MAX_TRIAL_STEPS_FIELD_NUMBER: _ClassVar[int]
    SAFE_DISTANCE_FIELD_NUMBER: _ClassVar[int]
    ARRIVAL_RADIUS_FIELD_NUMBER: _ClassVar[int]
    RAY_COUNT_FIELD_NUMBER: _ClassVar[int]
    RAY_RANGE_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    MASK_A0_FIELD_NUMBER: _ClassVar[int]
    NAV_MARGIN_FIELD_NUMBER: _ClassVar[int]
    MIN_TRIP_LENGTH_FIELD_NUMBER: _ClassVar[int]
    REWARDS_FIELD_NUMBER: _ClassVar[int]
    MASK_BLOCKED_MOVES_FIELD_NUMBER: _ClassVar[int]
    MASK_CONTACT_MOVES_FIELD_NUMBER: _ClassVar[int]
    ACTION_MODE_FIELD_NUMBER: _ClassVar[int]
    A0_MODE_FIELD_NUMBER: _ClassVar[int]
    agent_radius: float
    speed: float
    turn_rate: float
    turn_unit: TurnUnit
    max_trial_steps: int
    safe_distance: float
    arrival_radius: float
    ray_count: int
    ray_range: float
    observation: ObservationPreset
    mask_a0: bool
    nav_margin: float
    min_trip_length: float
    rewards: RewardConfig
    mask_blocked_moves: bool
    mask_contact_moves: bool
    action_mode: ActionMode
    a0_mode: A0Mode
    def __init__(self, agent_radius: _Optional[float] = ..., speed: _Optional[float] = ..., turn_rate: _Optional[float] = ..., turn_unit: _Optional[_Union[TurnUnit, str]] = ..., max_trial_steps: _Optional[int] = ..., safe_distance: _Optional[float] = ..., arrival_radius: _Optional[float] = ..., ray_count: _Optional[int] = ..., ray_range: _Optional[float] = ..., observation: _Optional[_Union[ObservationPreset, str]] = ..., mask_a0: _Optional[bool] = ..., nav_margin: _Optional[float] = ..., min_trip_length: _Optional[float] = ..., rewards: _Optional[_Union[RewardConfig, _Mapping]] = ..., mask_blocked_moves: _Optional[bool] = ..., mask_contact_moves: _Optional[bool] = ..., action_mode: _Optional[_Union[ActionMode, str]] = ..., a0_mode: _Optional[_Union[A0Mode, str]] = ...) -> None: ...

class ObservationField(_message.Message):
    __slots__ = ("name", "offset", "size", "low", "high", "description")
    NAME_FIELD_NUMBER: _ClassVar[int]
    OFFSET_FIELD_NUMBER: _ClassVar[int]
    SIZE_FIELD_NUMBER: _ClassVar[int]
    LOW_FIELD_NUMBER: _ClassVar[int]
    HIGH_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    name: str
    offset: int
    size: int
    low: float
    high: float
    description: str
    def __init__(self, name: _Optional[str] = ..., offset: _Optional[int] = ..., size: _Optional[int] = ..., low: _Optional[float] = ..., high: _Optional[float] = ..., description: _Optional[str] = ...) -> None: ...

class ObservationSpec(_message.Message):
    __slots__ = ("fields", "size", "dtype")
    FIELDS_FIELD_NUMBER: _ClassVar[int]
    SIZE_FIELD_NUMBER: _ClassVar[int]
    DTYPE_FIELD_NUMBER: _ClassVar[int]
    fields: _containers.RepeatedCompositeFieldContainer[ObservationField]
    size: int
    dtype: _tensor_pb2.DataType
    def __init__(self, fields: _Optional[_Iterable[_Union[ObservationField, _Mapping]]] = ..., size: _Optional[int] = ..., dtype: _Optional[_Union[_tensor_pb2.DataType, str]] = ...) -> None: ...

class ActionSpec(_message.Message):
    __slots__ = ("action_names", "continuous_size", "max_speed", "continuous_names")
    ACTION_NAMES_FIELD_NUMBER: _ClassVar[int]
    CONTINUOUS_SIZE_FIELD_NUMBER: _ClassVar[int]
    MAX_SPEED_FIELD_NUMBER: _ClassVar[int]
    CONTINUOUS_NAMES_FIELD_NUMBER: _ClassVar[int]
    action_names: _containers.RepeatedScalarFieldContainer[str]
    continuous_size: int
    max_speed: float
    continuous_names: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, action_names: _Optional[_Iterable[str]] = ..., continuous_size: _Optional[int] = ..., max_speed: _Optional[float] = ..., continuous_names: _Optional[_Iterable[str]] = ...) -> None: ...

class BehaviorSpec(_message.Message):
    __slots__ = ("observation", "action")
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    observation: ObservationSpec
    action: ActionSpec
    def __init__(self, observation: _Optional[_Union[ObservationSpec, _Mapping]] = ..., action: _Optional[_Union[ActionSpec, _Mapping]] = ...) -> None: ...

class Limits(_message.Message):
    __slots__ = ("max_sessions", "max_agents_per_session", "max_worlds_per_session", "max_message_bytes", "session_idle_timeout_seconds")
    MAX_SESSIONS_FIELD_NUMBER: _ClassVar[int]
    MAX_AGENTS_PER_SESSION_FIELD_NUMBER: _ClassVar[int]
    MAX_WORLDS_PER_SESSION_FIELD_NUMBER: _ClassVar[int]
    MAX_MESSAGE_BYTES_FIELD_NUMBER: _ClassVar[int]
    SESSION_IDLE_TIMEOUT_SECONDS_FIELD_NUMBER: _ClassVar[int]
    max_sessions: int
    max_agents_per_session: int
    max_worlds_per_session: int
    max_message_bytes: int
    session_idle_timeout_seconds: float
    def __init__(self, max_sessions: _Optional[int] = ..., max_agents_per_session: _Optional[int] = ..., max_worlds_per_session: _Optional[int] = ..., max_message_bytes: _Optional[int] = ..., session_idle_timeout_seconds: _Optional[float] = ...) -> None: ...

class GetSpecRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class GetSpecResponse(_message.Message):
    __slots__ = ("protocol_version", "server_version", "default_behavior_spec", "scenario_names", "limits", "default_config")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    SERVER_VERSION_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_BEHAVIOR_SPEC_FIELD_NUMBER: _ClassVar[int]
    SCENARIO_NAMES_FIELD_NUMBER: _ClassVar[int]
    LIMITS_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_CONFIG_FIELD_NUMBER: _ClassVar[int]
    protocol_version: int
    server_version: str
    default_behavior_spec: BehaviorSpec
    scenario_names: _containers.RepeatedScalarFieldContainer[str]
    limits: Limits
    default_config: WorldConfig
    def __init__(self, protocol_version: _Optional[int] = ..., server_version: _Optional[str] = ..., default_behavior_spec: _Optional[_Union[BehaviorSpec, _Mapping]] = ..., scenario_names: _Optional[_Iterable[str]] = ..., limits: _Optional[_Union[Limits, _Mapping]] = ..., default_config: _Optional[_Union[WorldConfig, _Mapping]] = ...) -> None: ...

class ListScenariosRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ScenarioInfo(_message.Message):
    __slots__ = ("name", "description", "default_agent_count", "arena_size", "definition")
    NAME_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_AGENT_COUNT_FIELD_NUMBER: _ClassVar[int]
    ARENA_SIZE_FIELD_NUMBER: _ClassVar[int]
    DEFINITION_FIELD_NUMBER: _ClassVar[int]
    name: str
    description: str
    default_agent_count: int
    arena_size: float
    definition: str
    def __init__(self, name: _Optional[str] = ..., description: _Optional[str] = ..., default_agent_count: _Optional[int] = ..., arena_size: _Optional[float] = ..., definition: _Optional[str] = ...) -> None: ...

class ListScenariosResponse(_message.Message):
    __slots__ = ("scenarios",)
    SCENARIOS_FIELD_NUMBER: _ClassVar[int]
    scenarios: _containers.RepeatedCompositeFieldContainer[ScenarioInfo]
    def __init__(self, scenarios: _Optional[_Iterable[_Union[ScenarioInfo, _Mapping]]] = ...) -> None: ...

class ResetRequest(_message.Message):
    __slots__ = ("session_id", "scenario_name", "inline_scenario", "agent_count", "world_count", "seed", "config", "observation_dtype", "arena_size")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SCENARIO_NAME_FIELD_NUMBER: _ClassVar[int]
    INLINE_SCENARIO_FIELD_NUMBER: _ClassVar[int]
    AGENT_COUNT_FIELD_NUMBER: _ClassVar[int]
    WORLD_COUNT_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_DTYPE_FIELD_NUMBER: _ClassVar[int]
    ARENA_SIZE_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    scenario_name: str
    inline_scenario: str
    agent_count: int
    world_count: int
    seed: int
    config: WorldConfig
    observation_dtype: _tensor_pb2.DataType
    arena_size: float
    def __init__(self, session_id: _Optional[str] = ..., scenario_name: _Optional[str] = ..., inline_scenario: _Optional[str] = ..., agent_count: _Optional[int] = ..., world_count: _Optional[int] = ..., seed: _Optional[int] = ..., config: _Optional[_Union[WorldConfig, _Mapping]] = ..., observation_dtype: _Optional[_Union[_tensor_pb2.DataType, str]] = ..., arena_size: _Optional[float] = ...) -> None: ...

class ResetResponse(_message.Message):
    __slots__ = ("session_id", "behavior_spec", "batch")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    BEHAVIOR_SPEC_FIELD_NUMBER: _ClassVar[int]
    BATCH_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    behavior_spec: BehaviorSpec
    batch: StepBatch
    def __init__(self, session_id: _Optional[str] = ..., behavior_spec: _Optional[_Union[BehaviorSpec, _Mapping]] = ..., batch: _Optional[_Union[StepBatch, _Mapping]] = ...) -> None: ...

class DecisionSteps(_message.Message):
    __slots__ = ("agent_ids", "observations", "rewards", "action_mask")
    AGENT_IDS_FIELD_NUMBER: _ClassVar[int]
    OBSERVATIONS_FIELD_NUMBER: _ClassVar[int]
    REWARDS_FIELD_NUMBER: _ClassVar[int]
    ACTION_MASK_FIELD_NUMBER: _ClassVar[int]
    agent_ids: _tensor_pb2.Tensor
    observations: _tensor_pb2.Tensor
    rewards: _tensor_pb2.Tensor
    action_mask: _tensor_pb2.Tensor
    def __init__(self, agent_ids: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., observations: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., rewards: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., action_mask: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ...) -> None: ...

class TerminalSteps(_message.Message):
    __slots__ = ("agent_ids", "observations", "rewards", "outcomes", "interrupted")
    AGENT_IDS_FIELD_NUMBER: _ClassVar[int]
    OBSERVATIONS_FIELD_NUMBER: _ClassVar[int]
    REWARDS_FIELD_NUMBER: _ClassVar[int]
    OUTCOMES_FIELD_NUMBER: _ClassVar[int]
    INTERRUPTED_FIELD_NUMBER: _ClassVar[int]
    agent_ids: _tensor_pb2.Tensor
    observations: _tensor_pb2.Tensor
    rewards: _tensor_pb2.Tensor
    outcomes: _containers.RepeatedScalarFieldContainer[Outcome]
    interrupted: _containers.RepeatedScalarFieldContainer[bool]
    def __init__(self, agent_ids: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., observations: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., rewards: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., outcomes: _Optional[_Iterable[_Union[Outcome, str]]] = ..., interrupted: _Optional[_Iterable[bool]] = ...) -> None: ...

class Vec2(_message.Message):
    __slots__ = ("x", "y")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ...) -> None: ...

class TrialRecord(_message.Message):
    __slots__ = ("agent_id", "start", "goal", "shortest_length", "travelled_distance", "step_count", "outcome")
    AGENT_ID_FIELD_NUMBER: _ClassVar[int]
    START_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    SHORTEST_LENGTH_FIELD_NUMBER: _ClassVar[int]
    TRAVELLED_DISTANCE_FIELD_NUMBER: _ClassVar[int]
    STEP_COUNT_FIELD_NUMBER: _ClassVar[int]
    OUTCOME_FIELD_NUMBER: _ClassVar[int]
    agent_id: int
    start: Vec2
    goal: Vec2
    shortest_length: float
    travelled_distance: float
    step_count: int
    outcome: Outcome
    def __init__(self, agent_id: _Optional[int] = ..., start: _Optional[_Union[Vec2, _Mapping]] = ..., goal: _Optional[_Union[Vec2, _Mapping]] = ..., shortest_length: _Optional[float] = ..., travelled_distance: _Optional[float] = ..., step_count: _Optional[int] = ..., outcome: _Optional[_Union[Outcome, str]] = ...) -> None: ...

class StepBatch(_message.Message):
    __slots__ = ("decision_steps", "terminal_steps", "trials", "seen_agent_counts", "step_index")
    DECISION_STEPS_FIELD_NUMBER: _ClassVar[int]
    TERMINAL_STEPS_FIELD_NUMBER: _ClassVar[int]
    TRIALS_FIELD_NUMBER: _ClassVar[int]
    SEEN_AGENT_COUNTS_FIELD_NUMBER: _ClassVar[int]
    STEP_INDEX_FIELD_NUMBER: _ClassVar[int]
    decision_steps: DecisionSteps
    terminal_steps: TerminalSteps
    trials: _containers.RepeatedCompositeFieldContainer[TrialRecord]
    seen_agent_counts: _tensor_pb2.Tensor
    step_index: int
    def __init__(self, decision_steps: _Optional[_Union[DecisionSteps, _Mapping]] = ..., terminal_steps: _Optional[_Union[TerminalSteps, _Mapping]] = ..., trials: _Optional[_Iterable[_Union[TrialRecord, _Mapping]]] = ..., seen_agent_counts: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., step_index: _Optional[int] = ...) -> None: ...

class ActionBatch(_message.Message):
    __slots__ = ("agent_ids", "actions", "velocities")
    AGENT_IDS_FIELD_NUMBER: _ClassVar[int]
    ACTIONS_FIELD_NUMBER: _ClassVar[int]
    VELOCITIES_FIELD_NUMBER: _ClassVar[int]
    agent_ids: _tensor_pb2.Tensor
    actions: _tensor_pb2.Tensor
    velocities: _tensor_pb2.Tensor
    def __init__(self, agent_ids: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., actions: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ..., velocities: _Optional[_Union[_tensor_pb2.Tensor, _Mapping]] = ...) -> None: ...

class StepRequest(_message.Message):
    __slots__ = ("session_id", "actions")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    ACTIONS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    actions: ActionBatch
    def __init__(self, session_id: _Optional[str] = ..., actions: _Optional[_Union[ActionBatch, _Mapping]] = ...) -> None: ...

class StepResponse(_message.Message):
    __slots__ = ("batch",)
    BATCH_FIELD_NUMBER: _ClassVar[int]
    batch: StepBatch
    def __init__(self, batch: _Optional[_Union[StepBatch, _Mapping]] = ...) -> None: ...

class StreamStepsRequest(_message.Message):
    __slots__ = ("session_id", "actions")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    ACTIONS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    actions: ActionBatch
    def __init__(self, session_id: _Optional[str] = ..., actions: _Optional[_Union[ActionBatch, _Mapping]] = ...) -> None: ...

class StreamStepsResponse(_message.Message):
    __slots__ = ("batch",)
    BATCH_FIELD_NUMBER: _ClassVar[int]
    batch: StepBatch
    def __init__(self, batch: _Optional[_Union[StepBatch, _Mapping]] = ...) -> None: ...

class CloseRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class CloseResponse(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...
