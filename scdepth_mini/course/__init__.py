"""The course machinery (layer 3): in-notebook checks, the question registry, releasing
exercises from solutions and grading a folder of submissions.

Notebooks use ``check(question_id, fn)`` and ``answer_or_reference(question_id, fn)``;
instructors use ``scdepth-mini release`` and ``scdepth-mini grade`` (docs/INSTRUCTORS.md).
"""
from scdepth_mini.course.checks import CheckResult, answer_or_reference, check
from scdepth_mini.course.registry import Question, get_question, load_questions, question

__all__ = ["CheckResult", "Question", "answer_or_reference", "check", "get_question",
           "load_questions", "question"]
