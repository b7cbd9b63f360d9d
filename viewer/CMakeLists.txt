# viewer: PNG pictures (floor plans, overlays). Not built yet.
bimloc_add_module(NAME viewer PUBLIC_LINKS bimloc::mapping)
