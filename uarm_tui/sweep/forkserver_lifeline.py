"""Imported by the sweep pool's fork server only (a preload module, see
``executors.PoolExecutor``): the import ties the fork server's life to the sweep's
(:func:`uarm_tui.sweep.lifeline.die_with_parent`), which is the one hook a fork
server offers before it starts serving."""

from uarm_tui.sweep.lifeline import die_with_parent

die_with_parent()
