# Run directories under outputs/<task>/; the working directory is not changed.
run:
  dir: outputs/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: outputs/${hydra.job.name}-multirun/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
# --help: the entry point's usage (hydra.help.header, in its config), its config groups, where the options are.
help:
  app_name: zoo.${hydra.job.name}
  footer: ""
  template: |-
    ${hydra.help.header}

    Config groups in conf/ (GROUP=OPTION; this command composes those its defaults list: --info defaults;
    data=_base is what the other data configs share):
    $APP_CONFIG_GROUPS
    Options: any key of the composed config as KEY=VALUE ('KEY=[a,b]' for a list, +KEY=VALUE to add one); the
    keys, their defaults and what they do are in conf/${hydra.job.config_name}.yaml and its groups' files.
    The whole composed config: python -m zoo.${hydra.job.name} --cfg job (one part of it: --cfg job --package data).
    Hydra's own flags (multirun -m, --multirun, sweeps, launchers): --hydra-help.
