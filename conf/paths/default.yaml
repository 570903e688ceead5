# Folders, relative to the directory you run from unless absolute.
data_dir: ${oc.env:PEGG_DATA_DIR,data}
log_dir: ${oc.env:PEGG_LOG_DIR,logs}
output_dir: ${hydra:runtime.output_dir}
