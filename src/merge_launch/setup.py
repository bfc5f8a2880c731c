from setuptools import find_packages, setup

package_name = "merge_launch"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["config/graph.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="The merge graph's launcher: graph description, process supervisor, recording and fault actions.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["merge_run = merge_launch.run:main",
                                      "merge_check = merge_launch.check:main",
                                      "merge_faults = merge_launch.fault_scenarios:main",
                                      "merge_soak = merge_launch.soak:main",
                                      "merge_bench_recording = merge_launch.bench_recording:main",
                                      "merge_bench_bridge = merge_launch.bench_bridge:main"]},
)
