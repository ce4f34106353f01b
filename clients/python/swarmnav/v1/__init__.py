"""Generated gRPC stubs of the swarmnav.v1 contract (scripts/generate_proto.py)."""
