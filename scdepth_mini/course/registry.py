"""The registry of graded questions (one :class:`Question` per function a student writes).

Each chapter's questions live in ``scdepth_mini/course/questions/chNN.py`` and register
themselves with the :func:`question` decorator on their case generator; nothing else has to
change to add a chapter (:func:`load_questions` imports every module of that package).

A question knows:
    id          "unproject" (unique over the course)
    chapter     "01" (a notebook for chapter NN is graded on chapter NN's questions)
    points      what a fully correct answer earns (cases passed / cases × points)
    function    the name the student's ``def`` must have in the notebook
    reference   the library's answer, with exactly the student's signature and return
    cases       seed -> one dict of keyword arguments (tensors, numbers, strings)
    edge        () -> list of keyword dicts that the grader adds to the secret seeds
    rtol, atol  tolerances of the comparison (see :mod:`scdepth_mini.course.compare`)
    ignore      optional kwargs -> bool array, True where a result element is not compared
                (e.g. pixels that land within rounding of the image border)
    library     names of library callables the answer may not call (AST check when grading)
    hint        printed by ``check`` when a case fails; it must not give the answer away
"""
from __future__ import annotations

import importlib
import pkgutil
import random
from dataclasses import dataclass, field
from typing import Any, Callable

PUBLIC_SEEDS = (0, 1, 2)
SECRET_CASES = 4  # random secret seeds per question, on top of its edge cases

Kwargs = dict[str, Any]


@dataclass(frozen=True)
class Question:
    """One graded exercise; see the module docstring for the fields."""
    id: str
    chapter: str
    points: float
    function: str
    reference: Callable[..., Any]
    cases: Callable[[int], Kwargs]
    hint: str
    edge: Callable[[], list[Kwargs]] = lambda: []
    rtol: float = 1e-4
    atol: float = 1e-5
    ignore: "Callable[..., Any] | None" = None
    library: tuple[str, ...] = ()
    time_limit: float = 10.0  # seconds per case inside check()
    module: str = field(default="", compare=False)

    def public_cases(self) -> list[Kwargs]:
        """The cases ``check()`` runs in the notebook (the same for every student)."""
        return [self.cases(seed) for seed in PUBLIC_SEEDS]

    def secret_cases(self, secret: int) -> list[Kwargs]:
        """The grader's cases: SECRET_CASES seeds drawn from ``secret``, then the edge cases."""
        rng = random.Random(f"{secret}:{self.id}")
        seeds = [rng.randrange(1000, 2 ** 31) for _ in range(SECRET_CASES)]
        return [self.cases(seed) for seed in seeds] + list(self.edge())

    def forbidden(self) -> tuple[str, ...]:
        """Library names an answer may not use: the reference's own name plus ``library``."""
        return tuple(dict.fromkeys((self.function, *self.library)))


QUESTIONS: dict[str, Question] = {}


def register(q: Question) -> Question:
    """Add ``q`` to the registry; ids are unique, and so are function names within a chapter."""
    if not q.id or not q.function.isidentifier():
        raise ValueError(f"question: expected an id and a Python name for function, got {q.id!r}, {q.function!r}")
    if not (len(q.chapter) == 2 and q.chapter.isdigit()):
        raise ValueError(f"question {q.id}: chapter: expected two digits like '01', got {q.chapter!r}")
    old = QUESTIONS.get(q.id)
    if old is not None and old.module != q.module:
        raise ValueError(f"question {q.id}: already registered by {old.module}")
    clash = [o.id for o in QUESTIONS.values()
             if o.chapter == q.chapter and o.function == q.function and o.id != q.id]
    if clash:
        raise ValueError(f"question {q.id}: chapter {q.chapter} already grades a function {q.function!r} ({clash[0]})")
    QUESTIONS[q.id] = q
    return q


def question(id: str, *, chapter: str, points: float, reference: Callable[..., Any], hint: str,
             function: "str | None" = None, **options: Any) -> Callable[[Callable[[int], Kwargs]], Callable[[int], Kwargs]]:
    """Decorator for a case generator ``cases(seed) -> kwargs`` that registers a :class:`Question`.

    ``function`` defaults to ``id``; ``options`` are the other :class:`Question` fields.
    """
    def wrap(cases: Callable[[int], Kwargs]) -> Callable[[int], Kwargs]:
        register(Question(id=id, chapter=chapter, points=points, function=function or id,
                          reference=reference, cases=cases, hint=hint, module=cases.__module__, **options))
        return cases
    return wrap


def load_questions() -> dict[str, Question]:
    """Import every ``scdepth_mini.course.questions.*`` module; returns the registry by id.

    Sorted by (chapter, registration order), which is the column order of the grade sheet.
    """
    package = importlib.import_module("scdepth_mini.course.questions")
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        importlib.import_module(f"{package.__name__}.{info.name}")
    order = {qid: i for i, qid in enumerate(QUESTIONS)}
    return dict(sorted(QUESTIONS.items(), key=lambda kv: (kv[1].chapter, order[kv[0]])))


def get_question(question_id: str) -> Question:
    """The registered question ``question_id``; a ValueError lists the known ids otherwise."""
    questions = load_questions()
    if question_id not in questions:
        raise ValueError(f"question_id: unknown question {question_id!r}; known: {', '.join(questions)}")
    return questions[question_id]


def chapter_questions(chapter: "str | None") -> list[Question]:
    """The questions of one chapter ("01"), or of every chapter when ``chapter`` is None."""
    return [q for q in load_questions().values() if chapter is None or q.chapter == chapter]
