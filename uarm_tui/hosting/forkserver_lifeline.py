"""Imported by a fork server only (a preload module, named first in every preload
list: :data:`uarm_tui.hosting.processes.LIFELINE`): the import ties the fork
server's life to its parent's, a sweep's or a run's
(:func:`uarm_tui.hosting.lifeline.die_with_parent`), which is the one hook a fork
server offers before it starts serving."""

from uarm_tui.hosting.lifeline import die_with_parent

die_with_parent()
