"""Designers behind one protocol, the design episode, and the choice of a design for the arm.

The composition layer: it sits above env, agents and robot so that they need not know of one
another (tests/test_layers.py). `PolicyDesigner` lives in `bridgecraft.designers.policy` and is
not re-exported here, because importing it imports torch.
"""

from bridgecraft.designers.choice import (
    SAMPLES,
    ChosenDesign,
    choose_design,
    choose_policy_design,
    make_design,
)
from bridgecraft.designers.episode import DesignOutcome, run_design, standing_designs
from bridgecraft.designers.oracle import OracleDesigner
from bridgecraft.designers.protocol import Designer
from bridgecraft.designers.registry import DESIGNERS, make_designer

__all__ = ["DESIGNERS", "SAMPLES", "ChosenDesign", "DesignOutcome", "Designer",
           "OracleDesigner", "choose_design", "choose_policy_design", "make_design",
           "make_designer", "run_design", "standing_designs"]
