from setuptools import find_packages, setup

package_name = "merge_recorder"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="MCAP recorder and Foxglove scene markers of the merge graph.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["recorder_node = merge_recorder.recorder_node:main",
                                      "scene_markers_node = merge_recorder.scene_markers_node:main",
                                      "recording_container = merge_recorder.recording_container:main",
                                      "merge_replay = merge_recorder.replay:main",
                                      "merge_recording_metrics = merge_recorder.recording_metrics:main",
                                      "merge_repair_mcap = merge_recorder.repair:main"]},
)
