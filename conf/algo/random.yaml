name: random
nulls: jammer      # jammer | random
