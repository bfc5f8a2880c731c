"""The run report: one HTML file (figures embedded) from a recording or from evaluate --json results."""
