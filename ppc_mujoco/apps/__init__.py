"""What the command line offers, as library functions: the summary, sweeps, studies,
fair baselines and the paper's figures."""
