# Where things go. Relative paths resolve against the directory the command was started in.
root_dir: ${hydra:runtime.cwd}
output_dir: ${hydra:runtime.output_dir}
# Extracted patches and estimated poses; shared by all runs. Override with ZOO_CACHE_DIR or paths.cache_dir=.
cache_dir: ${oc.env:ZOO_CACHE_DIR,${paths.root_dir}/outputs/cache}
