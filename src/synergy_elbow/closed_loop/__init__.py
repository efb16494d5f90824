"""The closed-loop virtual amputee (issue 14, docs/closed_loop.md): the source's reaching
test (SPEC §8) simulated in MuJoCo, the elbow driven live by the exported models.

* :mod:`.user`: the simulated user's body and motor-control model;
* :mod:`.sim`: one episode (rest -> target -> rest) with an elbow source;
* :mod:`.run`: every condition on one subject, the tidy tables;
* :mod:`.figures`: success, movement time, fingertip paths, the animation.
"""
