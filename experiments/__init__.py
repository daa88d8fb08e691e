"""The thesis reproductions (``tapjax reproduce``): each module names the figure or table
it reproduces, computes and saves raw numbers (CSV) before plotting them, prints its
numbers beside the thesis's, and has a ``--quick`` mode that the tests run.  Installed
with the package as ``tapjax.experiments``; each also runs alone
(``python experiments/disk_displacement_functions.py --quick``)."""
