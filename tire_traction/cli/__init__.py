"""The command-line front ends (argparse only; the work is done by the library).

``tire-traction SUBCOMMAND`` (:mod:`.main`) and the ROS executables ``replay``, ``play``,
``estimate`` and ``estimator`` call the ``main(argv)`` of these modules.  No library module
imports this package.
"""
