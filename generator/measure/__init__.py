"""Stage 6, measuring forms on compiled tapes: `--form best`'s choice of each constraint's form (fed back
into the C the earlier stages write) and `ivdesign forms`' tightness table.

Importing this package imports nothing.
"""
