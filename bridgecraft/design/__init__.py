"""Designers that produce blueprints without learning."""

from bridgecraft.design.oracle import DesignError, design, min_blocks, min_blocks_or_none

__all__ = ["DesignError", "design", "min_blocks", "min_blocks_or_none"]
