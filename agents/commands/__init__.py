"""The command-line programs, each a module with ``main(argv=None) -> int`` behind a console
command of ``pyproject.toml`` (and a ``scripts/<name>.py`` shim that calls it):

========================  ==========================================  ===========================
command                   module                                      shim
========================  ==========================================  ===========================
``ev-srm-train``          :mod:`agents.train`                         ``scripts/train.py``
``ev-srm-evaluate``       :mod:`agents.commands.evaluate`             ``scripts/evaluate.py``
``ev-srm-compare``        :mod:`agents.commands.compare`              ``scripts/compare_agent.py``
``ev-srm-reproduce``      :mod:`agents.commands.reproduce`            ``scripts/reproduce_paper.py``
``ev-srm-build-lut``      :mod:`agents.commands.build_lut`            ``scripts/build_lut.py``
``ev-srm-tune-baselines`` :mod:`agents.commands.tune_baselines`       ``scripts/tune_baselines.py``
``ev-srm-tune``           :mod:`agents.commands.tune`                 ``scripts/tune.py``
``ev-srm-sweep``          :mod:`agents.commands.sweep`                ``scripts/sweep.py``
========================  ==========================================  ===========================

They share :mod:`agents.commands.common`: argument checks that end in a one-line argparse error
(exit status 2) before any work, defaults shown in ``--help``, and tqdm progress bars on stderr
(off with ``--quiet``, and when stderr is no terminal). Outputs go under ``--out``, by default
``runs/`` (training) or ``results/`` (the others; ``results/<split>/`` for a comparison on a
split other than the test split) in the current directory, never into the package; inputs
(tables, cycles, hyperparameters, the shipped agent) are package data, so the commands run from
any folder of any install.
"""
