"""The command as a process: progress lines on stderr, SIGINT and SIGTERM, child processes
that end with their parent, what libraries print.

May use the standard library and ``twin.errors`` only; used by the commands and the run folder.
"""
