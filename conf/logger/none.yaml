# no logger at all (quick debugging); metrics still show in the progress bar
{}
