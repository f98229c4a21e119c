"""Figure functions behind the chapters' sliders, one module per chapter topic (timed in
``benchmarks/``)."""
