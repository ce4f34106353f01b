"""Unity ML-Agents' protocol (communication API 1.5.0, mlagents-envs 0.28.0) for swarmnav worlds.

``swarmnav-mlagents-env`` (`swarmnav_server.cli.mlagents_env`) stands in for a Unity
player: the real, unmodified ``mlagents_envs.environment.UnityEnvironment`` starts it
(``file_name=`` the command's path) or waits for it on the editor port 5004
(``file_name=None``), then resets, steps and closes it. The simulator core knows
nothing of this package.

Modules:

- ``proto/``: stubs generated from ``proto/mlagents/communicator_objects/*.proto``, our
  mirror of Unity's messages (package ``communicator_objects``, same field numbers and
  types; the service ``UnityToExternalProto.Exchange``);
- `communicator`: the gRPC client end (the trainer is the server), one call at a time,
  no deadline, no retry;
- `messages`: handshake, brain parameters, `StepBatch` → AgentInfo list, actions back;
- `side_channels`: side-channel framing and the channels we read or write;
- `settings`: what a reset builds, and environment parameters → overrides;
- `player`: the loop: handshake, then RESET / STEP until the trainer closes.

How a world looks to mlagents_envs:

- one behavior, ``Navigator?team=0`` (``--behavior-name``), announced with its brain
  parameters in the first reset's output;
- actions: one discrete branch of 6 (a0 .. a5), no continuous actions; with
  ``--action-mode velocity``, no branch but 2 continuous actions, (vx, vy) in the agent's
  frame (x ahead, y to the left) in ML-Agents' range [-1, 1], times v0, no action masks,
  and an entry without 2 finite values replaced by (0, 0) (stay);
- observations: one rank-1 float observation of the preset's size (96 for ``default``,
  90 for ``paper``), named after the preset, dimension property NONE;
- action masks: 6 bools per deciding agent, True = unavailable; a0 is masked in
  pure-RL mode (``--mask-a0``); an action out of range or masked is replaced by a1
  (stay), with a warning;
- agents: id = world * N + slot, kept across trials (as Unity's agents keep theirs);
  every agent decides every step. An agent whose trial ended appears first as a
  ``done`` entry (final observation and reward; ``max_step_reached`` for timeouts: the
  TerminalSteps' ``interrupted``), then, re-initialised, as a decision entry with the
  same id, reward 0 and its new trial's first observation;
- rewards: the world's (+1 arrival, -0.5 collision, +0.00005 for a0, -0.0001 per step).

Side channels: EnvironmentParametersChannel floats and samplers become overrides at the
next reset (`settings`: ``agents``, ``worlds``, ``seed``, ``sensor_range``, world config
numbers, reward terms); EngineConfigurationChannel and the training-analytics channel
are read and ignored (logged); unknown channels are logged and ignored. We write
StatsSideChannel messages: for every ended trial ``Swarmnav/Success Rate``,
``Swarmnav/Collision Rate`` and ``Swarmnav/Timeout Rate`` (0 or 1) and, if it arrived,
``Swarmnav/EDP``, all AVERAGE, so ML-Agents' stats plumbing reports the period's rates
and mean EDP. ``--stats auto`` (the default) sends them only to ``mlagents-learn``
(known by its training-analytics message), since mlagents_envs warns once per record
on a channel that a low-level API script did not register; ``--stats on`` sends them
to anyone.

Ends: a response with status 400 (``env.close()``), a QUIT command, or a call ended
CANCELLED / UNAVAILABLE (the trainer stopped or died) end the process with 0, as do
SIGTERM and SIGINT; a protocol violation or a failed call exits 1.
"""
