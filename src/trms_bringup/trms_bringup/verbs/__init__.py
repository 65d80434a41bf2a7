"""The ``trms`` verbs, a module per group: each gives ``add_<verb>(sub)``, its parser, and
``cmd_<verb>(args)``, what it does (``trms_bringup.cli`` assembles them)."""
