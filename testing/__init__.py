"""Tools for the tests and the benchmarks, not the product: launchers of real servers, workers
and Redis (``launch``) and the fault injection the service runs only when
``TEXGEN_FAULT_INJECTION`` is on (``faults``)."""
