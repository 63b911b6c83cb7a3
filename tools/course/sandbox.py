"""The grading kernel's sandbox: moved to :mod:`course_lib.grader.sandbox` (it ships
in the wheel, so a course folder needs no checkout)."""

from course_lib.grader.sandbox import (
    KERNEL_NAME,
    MEMORY_ENV,
    MEMORY_MB,
    MPL_CACHE_ENV,
    SCRATCH,
    SYSTEM,
    available,
    build_mpl_cache,
    bwrap_argv,
    kernelspec,
    main,
    memory_mb,
)

__all__ = [
    "KERNEL_NAME",
    "MEMORY_ENV",
    "MEMORY_MB",
    "MPL_CACHE_ENV",
    "SCRATCH",
    "SYSTEM",
    "available",
    "build_mpl_cache",
    "bwrap_argv",
    "kernelspec",
    "main",
    "memory_mb",
]

if __name__ == "__main__":  # a copy of this file is the hub's kernel module course_sandbox
    import sys

    raise SystemExit(main(sys.argv[1:]))
