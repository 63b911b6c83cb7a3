"""The instructor's side of grading: what nbgrader needs beyond its own code.

This subpackage is for graders only (``make autograde``, the Formgrader on the class
hub); students' notebooks never import it. It ships in the same wheel as the rest of
course_lib, so a course folder needs no checkout of the workbook: its generated
``nbgrader_config.py`` imports from the installed package.

Modules
-------
staging
    A submission is data, never a path: :func:`staging.stage` copies only regular
    files, bounded in size and number, into a fresh folder before any grading step.
config
    :func:`config.configure`, all that the course folder's ``nbgrader_config.py`` calls.
hooks
    What ``configure`` puts into nbgrader: staging, atomic writes, pages-only feedback.
repair
    Careless cells (duplicated, renamed, stripped, deleted) repaired before grading.
feedback
    Feedback without the hidden tests, with the notes of what grading dropped.
compiled
    Jinja's compiled templates kept per process, for every nbconvert exporter (the
    feedback pages here, the handout pages of ``tools.handout_render``).
state
    Notes, completion markers, temporary names and the leftovers of a killed run.
sandbox
    The grading kernel in bubblewrap (the kernelspec ``course-sandbox``).
trusted
    Scores computed in nbgrader's process from the values the kernel hands in.
exchange
    The class hub's exchange: submissions stored by the hub's exchange service in the
    name of the authenticated user, at the server's time; collect through staging.
nbexchange
    nbgrader exchange plugins (submit, collect, release feedback) for that exchange;
    imports nbgrader, which only the hub's environment needs.
"""
