from setuptools import find_packages, setup

package_name = "merge_live_view"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["config/live_view.param.yaml", "config/merge.foxglove-layout.json"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="The running merge graph served to Foxglove over its WebSocket protocol (foxglove-sdk).",
    license="Apache-2.0",
    entry_points={"console_scripts": ["live_view_node = merge_live_view.node:main"]},
)
