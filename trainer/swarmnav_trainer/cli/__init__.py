"""Command-line entry points of the trainer."""
