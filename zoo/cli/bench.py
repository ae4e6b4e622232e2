"""`python -m zoo.bench [suites=[simulator,icp,patches,models,handcrafted,api,matching,inference,tables,cache,
realism]]`: the project's benchmarks, figures as ratios to a baseline measured in the same run; writes
metrics.json and report.md."""
from __future__ import annotations

import hydra
import torch
from omegaconf import DictConfig

from datamodules.configs import CONFIG_DIR
from datamodules.params import check_choices
from zoo.benchmarks import (api, cache, handcrafted, icp, inference, matching, models, patches, realism, simulator,
                            tables)
from zoo.cli.app import clean_errors, machine, write_outputs

SUITES = {"simulator": simulator.run, "icp": icp.run, "patches": patches.run, "models": models.run,
          "handcrafted": handcrafted.run, "api": api.run, "matching": matching.run, "inference": inference.run,
          "tables": tables.run, "cache": cache.run, "realism": realism.run}


@hydra.main(config_path=str(CONFIG_DIR), config_name="bench", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    check_choices(cfg.suites, SUITES, "suites")
    metrics, sections = {}, [f"# Benchmarks\n\nmachine: {machine()}, torch {torch.__version__}\n"]
    for name in cfg.suites:
        suite_metrics, section = SUITES[name](cfg[name], cfg.data)
        metrics |= suite_metrics
        sections.append(section)
    write_outputs(cfg.paths.output_dir, metrics, "\n".join(sections))


if __name__ == "__main__":
    main()
