name: progressing
discrete: false        # finals on the target grid
per_timeslot: false    # every timeslot's positions as genes (under the speed limit)
