"""Graded questions, one module per chapter (``ch01.py`` … ``ch12.py``).

To add chapter NN's questions, write ``chNN.py`` here with, for each function the student
writes, a case generator decorated with :func:`scdepth_mini.course.registry.question`::

    @question("depth_inconsistency", chapter="04", points=2, hint="...",
              reference=lambda depth_computed, depth_sampled: losses.depth_inconsistency(...),
              edge=_edge_cases, library=("depth_inconsistency",))
    def _cases(seed: int) -> dict:
        g = torch.Generator().manual_seed(seed)
        return {"depth_computed": ..., "depth_sampled": ...}

:func:`scdepth_mini.course.registry.load_questions` imports every module of this package, so
no other file changes. Shared input makers are in :mod:`scdepth_mini.course.questions.inputs`.
"""
