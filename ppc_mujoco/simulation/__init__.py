"""Running scenarios: the one compiled loop, the plants behind it, sensing, events, results."""
