# algo=null_to_jammer: no parameters
name: null_to_jammer
