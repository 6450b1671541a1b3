"""Parallel actors feeding one learner: the report's "asynchronous methods ... to
decrease training time", for one run.

N actor processes (``[learn] actors``, ``train --actors N``) each own a simulator
and play episodes with a recent copy of the learner's values; the learner (the
calling process) applies their transitions in a fixed order, so a run is still
one run: one table or network, one episode count, one stopping rule, one CSV.

- :mod:`.messages`: what travels between them (assignments, played episodes).
- :mod:`.actor`: one actor, independent of how it is hosted.
- :mod:`.host`: what both hosts share (request and reply bytes, :class:`~.host.ActorHost`);
  :mod:`.local`: actors as local processes; :mod:`.ray_actors`: as Ray actors
  (both start processes through :mod:`uarm_tui.hosting`).
- :mod:`.driver`: the learner's side (rounds or async), used by the training run.
- :mod:`.hogwild`: actor-learners on one shared table or network (no central
  learner); :mod:`.shares`: what each kind of values shares.

``actors = 1`` is the serial run: the learner plays its own episodes, as it always has.
"""
