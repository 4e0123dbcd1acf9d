"""Planning and running: the suite files and the case matrix, the records of a case and a row,
the runner and its workers, the Dask executor, the run directory (store, lock, readers)."""
