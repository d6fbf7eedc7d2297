"""What each `bridgecraft` command does, without argparse and without printing.

One module per command group: functions of plain values that return results (or, for the
demo, yield them as they are made) and raise ValueError for input they refuse, naming the
value and the valid range. `bridgecraft/cli.py` parses the command line into these calls and
prints what they return. This is the top of the composition layer (tests/test_layers.py).
"""
