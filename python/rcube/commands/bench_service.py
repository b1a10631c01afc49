"""`rcube bench-service`: the service's latencies and its effect on the servo loop (make bench)."""

from . import add_bench_runs, add_device_option


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "bench-service", help="the service's latencies, and the servo loop with and without it (make bench)"))
    add_bench_runs(sp, "bench_service")
