"""Running the stages: the stage graph (the Makefile's rules are generated from it) and the Dask
client of the studies and the search. Imports only the standard library at import time."""
