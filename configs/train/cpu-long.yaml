# The `cpu` preset for longer than `make train`'s hour: 8 hours in as many parts as it
# takes (`awda train --preset cpu-long` again resumes runs/cpu-long, counting the minutes
# already spent). Only what differs from `cpu` is here.
extends: cpu
preset: cpu-long
minutes: 480
