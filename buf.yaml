version: v2
modules:
  - path: proto
    # proto/mlagents mirrors Unity ML-Agents' communicator_objects (its own root, imports
    # "communicator_objects/..."): it is its own module below.
    excludes:
      - proto/mlagents
  - path: proto/mlagents
    # Unity's names, enums and package must stay as they are for the real mlagents_envs to
    # talk to us, so the STANDARD style rules cannot apply: buf still compiles the module,
    # but does not lint it.
    lint:
      ignore:
        - proto/mlagents
lint:
  use:
    - STANDARD
breaking:
  use:
    - FILE
