"""Sub-commands of ``gt-fdi``; see :mod:`gt_fdi.cli` for the registration contract."""
