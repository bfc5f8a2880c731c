"""Recording (MCAP) and visualisation of the merge graph."""
