"""`rcube bench-view`: the 3D view's update rate, the browser's frame rate, and the servo loop with
and without a viewer (make bench)."""

from . import add_bench_runs, add_device_option


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "bench-view", help="the 3D view's rates, and the servo loop with and without a viewer (make bench)"))
    add_bench_runs(sp, "bench_view")
