"""The arm's build parameters: distances, tolerances and counts the build skills read.

One frozen dataclass so that a build's settings are one value that can be passed, compared
and varied. Why each value is what it is (what was measured or traced, on which design) is in
docs/ROBOT.md, "Build parameters and why".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BuildParams:
    # ---------------------------------------------------------------- grasping and moving
    approach_distance: float = 0.10  # m of straight approach and retreat along the grasp axis
    place_approaches: tuple[float, ...] = (0.10, 0.05)  # m back from the release pose, in turn
    steep_approach: float = np.radians(40.0)  # the least descent of an approach along y
    sideways_cosine: float = 0.5  # approach-to-vertical cosine below which a hand is sideways
    tilted_hand_cosine: float = np.cos(np.radians(1.0))  # above it a hand points straight down
    pre_place_rise: float = 0.02  # m the pre-place pose is above the backed-out one
    lift_height: float = 0.15  # m the block is lifted above the staging table after the grasp
    release_press: float = 0.002  # m below the resting pose the hand aims when letting go
    set_down_hover: float = 0.001  # m above the resting pose before the press
    settle_after_place: float = 0.6  # s waited after letting go
    home_tolerance: float = 0.01  # rad from the home pose that counts as home
    # m: the most a staged block's seen length may be off the designed block's to be taken for
    # it; half the smallest difference where the lengths on offer are nearer (`length_margin`)
    length_tolerance: float = 0.01
    # ---------------------------------------------------------------- decks and cracks
    abut_range: float = 0.012  # m: a seen deck end this near a new deck's end is its neighbour
    abut_clearance: float = 0.0005  # m left between abutting decks
    bridge_camera_size: tuple[int, int] = (960, 1280)  # pixels: ~0.9 mm per pixel on the deck
    crack_gap_tolerance: float = 0.0012  # m: wider gaps between seen deck points are cracks
    crack_limit: float = 0.0012  # m: a wider crack at a joint is pushed or slid shut
    push_tip_above_bottom: float = 0.008  # m from the deck's underside up to the fist's tip
    push_clearance: float = 0.003  # m the fist stands off the deck's end face before pushing
    push_room: float = 0.05  # m beyond a deck end that must be free of decks to push there
    push_standoff: float = 0.05  # m out from the end face where the fist comes down
    push_attempts: int = 3  # pushes of a joint's crack, each re-measured, while it stays
    slide_lift: float = 0.004  # m a block is lifted to slide it
    top_band: float = 0.004  # m around a top face's height that counts as that face
    deck_strip_half_width: float = 0.003  # m either side of x = 0 where deck tops are measured
    deck_gap_tolerance: float = 0.003  # m: nearer seen points belong to one surface
    deck_seen_fraction: float = 0.5  # of a block's length: a shorter seen stretch is no deck
    # ---------------------------------------------------------------- pillars
    stand_in_step: float = 0.01  # m between the stand-in spots tried for a pillar
    stand_in_range: float = 0.10  # m: the farthest stand-in spot from the pillar's target
    stand_in_clearance: float = 0.05  # m a stand-in keeps the fingers off the other pillars
    slide_attempts: int = 3  # slides of a stood-in pillar towards its target, each re-measured
    slide_tolerance: float = 0.002  # m: a pillar seen this near its target is not slid further
    upright_grip_below_top: float = 0.045  # m below its top where an upright block is gripped
    finger_clearance: float = 0.003  # m the open fingers keep from a cliff or block in a slide
    cliff_spot_inset: float = 0.12  # m in from a cliff's edge where a pillar is stood on its top
    cliff_spot_x: float = 0.05  # m towards the arm of that cliff-top spot
    pillar_cosine: float = np.cos(np.radians(5.0))  # within 5 degrees of vertical: a pillar
    # ---------------------------------------------------------------- the held block, seen
    held_end_from: float = 0.045  # m from the held block's centre beyond which its top is seen
    held_top_band: float = 0.012  # m around the modelled top face where seen points count
    held_end_reach: float = 0.01  # m past a held deck's modelled ends where its ends are looked for
    deck_sine: float = np.sin(np.radians(3.0))  # a long axis this near horizontal: a deck
    held_min_points: int = 50  # fewer seen points leave the hand's model of the block as is


BUILD_PARAMS = BuildParams()  # the parameters every build uses unless given others
