"""Writers: the run directory, atomic files, summary.json, CSV, figures and console tables."""
