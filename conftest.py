"""The repository's root conftest: loads the plugin that runs strict nbval on each
notebook's one shared execution and gives every test the ``executed_notebook`` fixture
(tools/nbval_executed.py), whatever paths pytest is given."""

pytest_plugins = ["tools.nbval_executed", "pytester"]
