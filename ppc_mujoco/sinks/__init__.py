"""Recording formats: MCAP (the data contract: ``mcap`` the sink and the names to import,
``mcap_codec`` the names and encoding, ``mcap_writer`` the bulk message writer, ``mcap_reader``
the reader), Rerun (the paper's figures: ``rerun`` the sink, ``rerun_layout`` the blueprint and
the cameras' framing), comparison of recordings, and replay (re-run a recording's scenario,
rebuild its ``.rrd``); ``files``: how every output is written (temporary names, atomic moves,
write errors); ``outputs``: the sinks of a run (``run_sinks``), for the command line and the
API alike."""
