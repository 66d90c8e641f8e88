"""Recording formats: MCAP (the data contract, for regression and other tools) and
Rerun (for looking at a run). Each module holds its names as constants and reads and
writes side by side."""
