# What an episode's recording (episode.rrd) keeps of the cameras. The policy's own input
# (the resized frames it was given) is kept with every chunk whatever this says.
# Override with --set recording.<key>=<value> (e.g. --set recording.image_hz=null).
image_hz: 5.0                 # full-size frames kept at most this often (Hz); null: every frame
image_cameras: [cam_high]     # cameras whose full-size frames are kept; null: all
routing_trace: true           # a local CoRE-VLA's routing at every Euler step and draw
                              # (/policy/routing/trace, docs/routing.md); false: last step only
