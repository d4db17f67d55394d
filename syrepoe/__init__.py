"""The launcher: the ``syrepoe`` command (:mod:`syrepoe.cli`), the stack's processes on one
host (:mod:`syrepoe.launch`: ``syrepoe episode`` and ``syrepoe up``) and compose.yaml
(:mod:`syrepoe.compose`). It stands on the services and ``shared/``; nothing imports it."""
