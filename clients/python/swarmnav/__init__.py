"""swarmnav client: drive a swarmnav simulator over gRPC.

The low-level :class:`Client` follows ``mlagents_envs`` (spec, DecisionSteps /
TerminalSteps, actions); ``swarmnav.gymnasium`` and ``swarmnav.pettingzoo`` adapt it
to those libraries (optional extras, imported only by those modules).
"""

from importlib.metadata import PackageNotFoundError, version

from .client import Client
from .errors import (
    DeadlineExceededError,
    FailedPreconditionError,
    InternalError,
    InvalidArgumentError,
    NotFoundError,
    ResourceExhaustedError,
    SwarmnavError,
    UnauthenticatedError,
    UnavailableError,
)
from .steps import (
    TRIAL_DTYPE,
    BehaviorSpec,
    DecisionStep,
    DecisionSteps,
    Limits,
    ObservationField,
    Outcome,
    ScenarioInfo,
    ServerSpec,
    TerminalStep,
    TerminalSteps,
)

try:
    __version__ = version("swarmnav")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0.0.0"

__all__ = [
    "TRIAL_DTYPE",
    "BehaviorSpec",
    "Client",
    "DeadlineExceededError",
    "DecisionStep",
    "DecisionSteps",
    "FailedPreconditionError",
    "InternalError",
    "InvalidArgumentError",
    "Limits",
    "NotFoundError",
    "ObservationField",
    "Outcome",
    "ResourceExhaustedError",
    "ScenarioInfo",
    "ServerSpec",
    "SwarmnavError",
    "TerminalStep",
    "TerminalSteps",
    "UnauthenticatedError",
    "UnavailableError",
    "__version__",
]
