"""The `toolkit bench` workloads, one `bench_<name>.py` each with `run(quick) -> rows`."""
