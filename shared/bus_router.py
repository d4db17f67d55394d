"""``python -m shared.bus_router``: the router process (the same as ``syrepoe-router``)."""

from shared.bus import router_main

if __name__ == "__main__":
    raise SystemExit(router_main())
