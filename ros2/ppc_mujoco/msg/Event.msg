# Something that happened during a run (bound crossed, run stopped, ...).
float64 t          # simulation time [s]
string kind        # short tag, e.g. bound_crossed
string message     # a sentence for people
