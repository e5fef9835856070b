name: null_to_jammer
