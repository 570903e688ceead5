run:
  dir: ${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: ${paths.log_dir}/${task_name}/multiruns/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
# refuse a run into a folder that holds another run's records (pegg.cli.common.FreshRunFolder)
callbacks:
  fresh_run_folder:
    _target_: pegg.cli.common.FreshRunFolder
