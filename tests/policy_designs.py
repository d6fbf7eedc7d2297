"""Designs of the shipped policy that tests replay (plain data, shared by several test files)."""

from bridgecraft.blueprint import Instruction

# Its 0.396 m design, as it stands (`final_structure`): two pillars, a deck on the left one, a
# block leaning from the left cliff, and two leaning at -25 degrees. The first of those rests
# on the deck's right corner, reaching 3.9 mm past it; the arm set it down 1 mm and 1.3 degrees
# off and it slid off that corner (traced).
LEANING_GAP, LEANING_CENTER = 0.39625566574424986, -0.014220480329092976
LEANING_STRUCTURE = [
    Instruction(0, -0.07098, 0.05982, 90.0),
    Instruction(1, 0.10124, 0.05986, 90.0),
    Instruction(2, -0.07032, 0.14459, 0.0),
    Instruction(5, -0.18255, 0.17014, 28.017),
    Instruction(3, 0.05101, 0.16790, -25.384),
    Instruction(4, 0.17171, 0.16727, -24.154),
]
