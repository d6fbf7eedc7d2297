"""Designers by name, as the command line names them."""

from __future__ import annotations

from bridgecraft.designers.oracle import OracleDesigner
from bridgecraft.designers.protocol import Designer


def _policy_designer(**kwargs) -> Designer:
    from bridgecraft.designers.policy import PolicyDesigner  # torch only where a policy is used

    return PolicyDesigner(**kwargs)


DESIGNERS = {"oracle": OracleDesigner, "policy": _policy_designer}


def make_designer(name: str, **kwargs) -> Designer:
    """The designer called `name`, made with `kwargs` (the policy's: checkpoint, stochastic,
    seed)."""
    if name not in DESIGNERS:
        raise ValueError(f"unknown designer {name!r}; valid: {', '.join(sorted(DESIGNERS))}")
    return DESIGNERS[name](**kwargs)
