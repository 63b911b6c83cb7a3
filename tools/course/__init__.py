"""The nbgrader course built from the notebooks: student key, release, autograding.

* :mod:`tools.course.cells`     - our exercise markers, parsed once
* :mod:`tools.course.key`       - the student (hashed) key from ``data/answers.toml``
* :mod:`tools.course.source`    - instructor notebook -> nbgrader source notebook
* :mod:`tools.course.release`   - ``make release``: the course directory
* :mod:`tools.course.autograde` - ``make autograde``: grades, feedback, grades.csv
* :mod:`tools.course.sandbox`   - the grading kernel in bubblewrap (now
  :mod:`course_lib.grader.sandbox`, re-exported)

What nbgrader itself runs (config, staging, repairs, feedback, the sandbox launcher)
is in :mod:`course_lib.grader`, which ships in the wheel: a course folder needs no
checkout.
"""
