# survey: ToF simulator, filters, light and image databases (issues 3, 5, 6). Not built yet:
# the target only carries the dependency order model -> survey.
bimloc_add_module(NAME survey PUBLIC_LINKS bimloc::model)
