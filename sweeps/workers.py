"""Set-up of the worker processes of the LocalCluster a sweep starts (a Dask preload module).

Ctrl-C in a terminal reaches every process of the foreground group, the
worker processes too. Those of our own LocalCluster ignore it: the sweep's
process handles it (it writes the finished rows, then closes the cluster,
which stops them), and the workers do not print tracebacks of their own.
"""

import signal
import threading

from distributed import Worker

from freeswing.systems.arguments import check_arguments


def dask_setup(worker: Worker):
    """Dask calls it in each worker process as it starts (this module is its preload)."""
    del worker
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


check_arguments(globals())
