"""argparse types shared by the CLI's subcommands."""

from __future__ import annotations

import argparse


def seed(text: str) -> int:
    """A seed: a whole number, not negative (numpy's generators refuse one that is)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {value}")
    return value
