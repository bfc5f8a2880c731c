"""The merge graph live in Foxglove (merge_live_view.node)."""
