"""A learned episode on a real uArm Swift Pro: frame transform, reach check, the carry's
clearance and its lift, G-code, serial sender.

Pure Python on purpose: nothing here imports the simulator, the learner, the
dashboard or a heavy library at import time (pyserial is imported only when a
port is opened), so ``uarm-tui robot --gcode`` stays light and testable.
"""
