"""``python -m eemc train generators``: PAD -> LMA generators, Direct and AutoEncoder (thesis §5.4).

Runs :func:`eemc.generator_training.train_generators`: out-of-fold relabelling with
the trained classifier, random searches by clip-grouped cross-validation, the
autoencoder architecture choice, evaluation on the classifier's held-out clips and
the model folders; then :func:`eemc.results.generators_report.write_generators_report`:
the report and the figures.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from eemc.pad_regressor import GAIT_REGRESSORS_DIR as DEFAULT_CLASSIFIER_DIR
from eemc.commands.train import add_docs_argument, make_config, run_training
from eemc.generators import DEFAULT_MODEL_DIR

HELP = "Train the PAD -> LMA feature generators (Direct and/or AutoEncoder)."


def _architectures(text: str) -> tuple[tuple[int, ...], ...]:
    try:
        architectures = tuple(tuple(int(size) for size in part.split("-")) for part in text.split(",") if part)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected encoder hidden sizes like 20-15-10,32-16, not {text!r}") from None
    if not architectures:
        raise argparse.ArgumentTypeError("give at least one architecture")
    return architectures


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from eemc.generator_fitting import SEARCH_MODES, GeneratorTrainingConfig

    defaults = GeneratorTrainingConfig()
    parser.add_argument("--method", choices=("ae", "direct", "both"), default="both",
                        help="which generator to train (default both)")
    parser.add_argument("--classifier", type=Path, default=DEFAULT_CLASSIFIER_DIR,
                        help=f"trained PAD regressors whose data and recipe relabel the generators' "
                             f"(default {DEFAULT_CLASSIFIER_DIR}, the gait set; models/classifier "
                             f"gives the thesis's 25 features)")
    parser.add_argument("--data", type=Path, default=None,
                        help="dataset CSV (default: the classifier's training file under data/; must match it)")
    parser.add_argument("--out", type=Path, default=DEFAULT_MODEL_DIR,
                        help=f"generators folder; each method goes to OUT/ae, OUT/direct (default {DEFAULT_MODEL_DIR})")
    add_docs_argument(parser)
    parser.add_argument("--draws", type=int, default=defaults.num_draws,
                        help=f"random-search draws from Table 5.3's grid (default {defaults.num_draws})")
    parser.add_argument("--folds", type=int, default=defaults.num_folds,
                        help=f"clip-grouped CV folds of the searches (default {defaults.num_folds})")
    parser.add_argument("--search", choices=SEARCH_MODES, default=defaults.search,
                        help="each regressor its own best draw, or one shared draw (default per-feature)")
    parser.add_argument("--relabel-folds", type=int, default=defaults.relabel_folds,
                        help=f"clip-grouped folds of the out-of-fold relabelling (default {defaults.relabel_folds})")
    parser.add_argument("--rounds", type=int, default=defaults.num_boost_rounds,
                        help=f"trees per regressor (default {defaults.num_boost_rounds})")
    parser.add_argument("--architectures", type=_architectures, default=defaults.architectures,
                        help="encoder hidden sizes to compare, e.g. 20-15-10,32-16 (default "
                             + ",".join("-".join(map(str, a)) for a in defaults.architectures) + ")")
    parser.add_argument("--latent-dim", type=int, default=defaults.latent_dim,
                        help=f"autoencoder latent features (default {defaults.latent_dim}, the thesis's)")
    parser.add_argument("--epochs", type=int, default=defaults.max_epochs,
                        help=f"autoencoder epoch limit (default {defaults.max_epochs}; early stopping)")
    parser.add_argument("--patience", type=int, default=defaults.patience)
    parser.add_argument("--nthread", type=int, default=defaults.nthread, help="XGBoost threads per fit")
    parser.add_argument("--tf-threads", type=int, default=defaults.tf_threads, help="TensorFlow threads")
    parser.add_argument("--no-ablation", action="store_true", help="skip the other-loss comparison")
    parser.add_argument("--decoder-refit", action="store_true",
                        help="refit a copy of the autoencoder's decoder on the latent regressors' codes "
                             "(off: the autoencoder's own decoder, as the thesis)")
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--quick", action="store_true",
                        help="a quick run: 3 draws, 3 folds, 3 relabelling folds, one small autoencoder, "
                             "60 epochs (overrides those flags)")


def config_from_args(args: argparse.Namespace):
    from eemc.generator_fitting import GeneratorTrainingConfig

    values = dict(seed=args.seed, methods=("ae", "direct") if args.method == "both" else (args.method,),
                  relabel_folds=args.relabel_folds, num_folds=args.folds, num_draws=args.draws,
                  search=args.search, num_boost_rounds=args.rounds, nthread=args.nthread,
                  architectures=args.architectures, latent_dim=args.latent_dim, max_epochs=args.epochs,
                  patience=args.patience, tf_threads=args.tf_threads, ablation=not args.no_ablation,
                  decoder_refit=args.decoder_refit)
    if args.quick:
        values.update(num_draws=3, num_folds=3, relabel_folds=3, architectures=((32, 16),), max_epochs=60,
                      patience=10)
    return make_config(GeneratorTrainingConfig, values)


def run(args: argparse.Namespace) -> int:
    from eemc.generator_training import train_generators
    from eemc.generators import METHOD_NAMES
    from eemc.results.generators_report import write_generators_report

    result = run_training(train_generators, write_generators_report, args.classifier, args,
                          config_from_args(args), data_path=args.data)
    for method, entry in result.report["methods"].items():
        rows = entry["metrics"]["round_trip_heldout"]
        print(f"{METHOD_NAMES[method]}: round-trip MAE P/A/D on held-out rows {rows['mae_pleasure']:.3f} / "
              f"{rows['mae_arousal']:.3f} / {rows['mae_dominance']:.3f}")
    return 0
