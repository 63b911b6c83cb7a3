"""The grading kernel's sandbox: moved to :mod:`course_lib.grader.sandbox` (it ships
in the wheel, so a course folder needs no checkout)."""

from course_lib.grader.sandbox import (
    KERNEL_NAME,
    MPL_CACHE_ENV,
    SCRATCH,
    SYSTEM,
    available,
    build_mpl_cache,
    bwrap_argv,
    kernelspec,
    main,
)

__all__ = [
    "KERNEL_NAME",
    "MPL_CACHE_ENV",
    "SCRATCH",
    "SYSTEM",
    "available",
    "build_mpl_cache",
    "bwrap_argv",
    "kernelspec",
    "main",
]

if __name__ == "__main__":  # a copy of this file is the hub's kernel module course_sandbox
    import sys

    raise SystemExit(main(sys.argv[1:]))
