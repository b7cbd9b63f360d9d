# registration: thesis baseline and our pipeline (issue 4). Not built yet.
bimloc_add_module(NAME registration PUBLIC_LINKS bimloc::survey)
