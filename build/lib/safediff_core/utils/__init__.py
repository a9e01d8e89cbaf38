"""Plumbing every layer may use: atomic writes, provenance records, a resilient process pool, the
notebook runner."""
