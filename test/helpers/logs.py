"""Reading a node's log directory while and after it runs (no ROS needed)."""
from pathlib import Path

import yaml


def log_counts(log_root):
    """(newest run directory, {topic: message count}) from its metadata.yaml (the node
    rewrites it every second), or (None, {}) before the node has created one."""
    runs = sorted(Path(log_root).glob('*/metadata.yaml'))
    if not runs:
        return None, {}
    meta = yaml.safe_load(runs[-1].read_text())['rosbag2_bagfile_information']
    return runs[-1].parent, {t['topic_metadata']['name']: t['message_count']
                             for t in meta['topics_with_message_count']}
