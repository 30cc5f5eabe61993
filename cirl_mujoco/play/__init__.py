"""Play as data: episodes kept as records (record.py) and human models fitted to them (fit.py)."""
