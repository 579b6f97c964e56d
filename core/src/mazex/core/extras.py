"""Optional dependencies: what each extra of ``mazex-core`` brings, and the one-line error of a
command that needs a missing one.

- ``plots``: matplotlib (``explore report``, ``explore tune``'s Copeland figure);
- ``dask``: dask and distributed (``--executor dask``);
- ``study``: both.

``make`` installs all of them; a plugin author's ``pip install mazex-core mazex-cli`` (plus the
plugins) runs ``explore run``, ``explore plugins`` and local sweeps without them.
"""

from __future__ import annotations

import importlib

from mazex.core.errors import ExploreError

EXTRAS = {"plots": ("matplotlib",), "dask": ("dask", "distributed"), "study": ("matplotlib", "dask", "distributed")}


class MissingExtra(ExploreError):
    """A command needs an optional dependency that is not installed."""


def require(extra: str, what: str) -> None:
    """Import the modules of ``extra`` or fail with a line naming the extra to install.

    :param what: the command or option that needs it, for the message.
    :raises MissingExtra: e.g. ``explore report needs matplotlib, which is not installed:
        pip install 'mazex-core[plots]'``.
    """
    for module in EXTRAS[extra]:
        try:
            importlib.import_module(module)
        except ImportError:
            raise MissingExtra(f"{what} needs {module}, which is not installed: "
                               f"pip install 'mazex-core[{extra}]' (or 'mazex-core[study]')") from None
