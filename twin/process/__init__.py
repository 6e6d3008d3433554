"""The command as a process: progress lines on stderr, SIGINT and SIGTERM, child processes
that end with their parent, the executors tasks run on (``executors``), the core count
(``cores``), what libraries print.

May use the standard library, Dask (when asked for) and ``twin.errors`` only; used by the
commands, the run folder, the engine and the studies.
"""
