"""Benchmarks on real recordings (`kinescore bench real`); the filter's and the transport's benches stay
beside their code (kinescore.filter.bench, kinescore.transport.bench)."""
