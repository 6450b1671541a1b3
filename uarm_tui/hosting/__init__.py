"""The ground floor of every process this project starts: sweeps (``uarm_tui.sweep``)
and parallel actors (``uarm_tui.learn.actors``) both stand on it, and it imports
neither (nor anything of the project but :mod:`uarm_tui.errors`).

Modules: ``processes`` (the start method and a worker context whose fork server
preloads what workers need), ``lifeline`` (a process dies with its parent),
``forkserver_lifeline`` (the preload module that ties a fork server to its
parent), ``watchdog`` (a local Ray's processes die with the process that started
it), ``ray_connection`` (the one way to reach Ray: a new local Ray, a cluster or
the Ray Client, with one-line errors).
"""
