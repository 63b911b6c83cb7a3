"""Feedback without answers: moved to :mod:`course_lib.grader.feedback` (the course
folder's config imports it from the installed package); kept here for old configs."""

from course_lib.grader.feedback import RedactTests, SubmissionNotes

__all__ = ["RedactTests", "SubmissionNotes"]
