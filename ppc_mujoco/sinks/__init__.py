"""Recording formats: MCAP (the data contract: write, read), Rerun (the paper's figures),
comparison of recordings, and replay (re-run a recording's scenario, rebuild its ``.rrd``);
``files``: how every output is written (temporary names, atomic moves, write errors);
``outputs``: the sinks of a run (``run_sinks``), for the command line and the API alike."""
