"""Built-in models, one module each with a ``MODEL``.

Nothing imports them from here: they are found like any plug-in, through the ``shimmy.models``
entry points declared in the project's ``pyproject.toml`` (see :mod:`dynamics.registry`).
"""
