# Parameters of the live_view node (merge_live_view/node.py: LiveViewParams says what each means). An unknown key
# stops start-up and is named.
live_view:
  ros__parameters:
    host: "127.0.0.1"        # this machine only; 0.0.0.0 serves every interface (anyone reaching the port sees it)
    port: 8765               # Foxglove's default; 0 picks a free port (logged)
    exclude: [""]            # fnmatch patterns of topics not served
    scene_rate: 20.0         # Hz (wall), at most
    max_plan_age_ticks: 5
