"""Where and how the studies' grid points run: the cached, resumable grid runner and its executors.

A study hands :meth:`GridRunner.run <validation.execution.runner.GridRunner.run>` a list of
parameter dicts and a point function; the runner answers from the point cache what it can and
sends the missing points to an executor, writing each record as it arrives.

=========================================  ===============================================================
module                                     what it holds
=========================================  ===============================================================
:mod:`validation.execution.runner`         :class:`~validation.execution.runner.GridRunner`: cache look-up,
                                           planning (serial or parallel), progress, storing results
:mod:`validation.execution.cache`          the point cache: keys, the code fingerprint, atomic JSON
                                           records, the default cache directory
:mod:`validation.execution.executors`      the executor protocol, ``call_point``, the serial executor
                                           and the local process pool
:mod:`validation.execution.dask_executor`  ``DaskExecutor``: a Dask scheduler or a LocalCluster
:mod:`validation.execution.interrupts`     Ctrl-C: wrapped interrupts, deferring SIGINT in blocking calls
:mod:`validation.execution.figure_saves`   the report's PNGs written by a second process (``figure_saves``)
:mod:`validation.execution.study_prefetch` leaf studies computed by a second process meanwhile (serial runs)
=========================================  ===============================================================

The command-line flags that choose an executor are :mod:`validation.cli.execution`.
"""
