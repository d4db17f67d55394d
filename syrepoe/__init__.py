"""syrepoe: SyRePOE (Symbolic Reasoning for Partially Observable Environments) in Python.

Installed, everything is under this one package: ``syrepoe.shared`` (what every service uses),
``syrepoe.services`` (one package per service), ``syrepoe.planning`` (the general planner) and
the launcher itself: the ``syrepoe`` command (:mod:`syrepoe.cli`), the stack's processes on one
host (:mod:`syrepoe.processes`, :mod:`syrepoe.supervisor`, :mod:`syrepoe.run`), one module per
command (:mod:`syrepoe.episode`, :mod:`syrepoe.up`, :mod:`syrepoe.store`, :mod:`syrepoe.compose`)
and Rerun's viewer (:mod:`syrepoe.viewer`). In a checkout, ``shared/``, ``services/``,
``planning/`` and ``ontology/`` stay at the root (the layout the project asks for): the links in
``syrepoe/`` make them its sub-packages, and the wheel holds real copies. The launcher stands on
the services and ``shared/``; nothing imports it.
"""

__version__ = "0.2.0"
