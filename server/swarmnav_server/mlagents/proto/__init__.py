"""Generated stubs of Unity ML-Agents' communicator_objects, mirrored in proto/mlagents/ (scripts/generate_proto.py)."""
