"""`rcube view`: the device live in the browser. On a running `rcube serve` by name, on the twin
started here (`--twin`), or a device file with no session (`--static`). The page is served on
127.0.0.1 unless --host says otherwise (with --allow-remote)."""

from __future__ import annotations

import sys

from . import add_device_option, add_page_options, load_device


def run(args) -> int:
    from .. import view
    from ..client import DEFAULT_ENDPOINT, Client, list_services

    if args.static and (args.twin or args.name):
        raise ValueError("--static shows a device file with no session: give no service name and no --twin")
    if not args.twin and not args.static and (args.scene or args.hand):
        raise ValueError("--scene and --hand start the twin: give --twin (a running service has its own)")
    if (args.twin or args.static) and (args.principal or args.zenoh_config):
        raise ValueError("--principal and --zenoh-config apply to a running service (NAME), not to --twin or --static")
    server = view.pages.start("rcube", args.host, args.port, args.allow_remote)
    svc = client = page = None
    try:
        if args.static:
            view.StaticView(server, load_device(args))
            view.serve_page(server, "the device file", not args.no_browser)
            return 0
        if args.twin:
            svc, name, endpoint = view.twin.start(load_device(args), scene=args.scene, hand=args.hand,
                                                  duration=args.duration)
        else:
            if args.device:
                raise ValueError("--device applies to --twin and --static: a running service has its own device")
            endpoint = args.connect or DEFAULT_ENDPOINT
            name = args.name
            if name is None:
                names = list_services(endpoint, config=args.zenoh_config)
                if len(names) != 1:
                    raise OSError(f"{len(names)} rcube services at {endpoint} ({', '.join(names) or 'none'}): name one")
                name = names[0]
        client = Client(name, endpoint, keys=["view", "status"], principal=args.principal, config=args.zenoh_config)
        page = view.LiveView(server, client).start()
        view.serve_page(server, f"service {name}", not args.no_browser,
                        until=(svc.finished if svc is not None else None))
        st = page.stats()
        print(f"rcube view: {st['frames']} frames in {st['seconds']:.1f} s ({st['rate_hz']:.1f} Hz)", file=sys.stderr)
        return 0
    finally:
        if page is not None:
            page.stop()
        if client is not None:
            client.close()
        if svc is not None:
            svc.stop()
        view.pages.stop(server)


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "view", help="the device live in the browser: mechanism, scene, forces, plots, controls",
        description="Serve a live 3D page (viser) of a running `rcube serve` NAME, or of the twin started here with "
                    "--twin, or of a device file with no session (--static). Its controls go through the service's "
                    "commands and lease. Served on 127.0.0.1 only, unless --host and --allow-remote."))
    sp.add_argument("name", nargs="?", metavar="NAME", help="the service to view (default: the only one at --connect)")
    sp.add_argument("--twin", action="store_true", help="start a live session on the twin and view it")
    sp.add_argument("--static", action="store_true", help="show the device file at a pose set with sliders, no session")
    sp.add_argument("--scene", metavar="NAME|FILE.toml", help="with --twin: the scene at the start")
    sp.add_argument("--hand", metavar="SCRIPT", help="with --twin: the twin's hand script (default free)")
    sp.add_argument("--duration", type=float, metavar="S", help="with --twin: stop the session after this long")
    sp.add_argument("--connect", metavar="ENDPOINT", help="where the service is (default tcp/127.0.0.1:7447)")
    sp.add_argument("--zenoh-config", metavar="FILE.json5",
                    help="a Zenoh configuration to start from (the user and password, or certificate, the service asks for)")
    sp.add_argument("--principal", metavar="ID",
                    help="command as this authenticated principal (a service run with --senders authenticated)")
    add_page_options(sp)
    sp.set_defaults(func=run)
