# Benchmarks: Google Benchmark programs and whole-process timing scripts.
