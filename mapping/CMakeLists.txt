# mapping: odometry, height images, occupancy grids, exports. Not built yet.
bimloc_add_module(NAME mapping PUBLIC_LINKS bimloc::registration)
