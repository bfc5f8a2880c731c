from setuptools import find_packages, setup

package_name = "merge_offline"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ['config/ddpg_default.yaml']),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description='Offline tools on the simulator: in-process evaluation (local processes or Ray), the agents it runs, DDPG training.',
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "merge_evaluate = merge_offline.evaluate_cli:main",
        "merge_train = merge_offline.train_cli:main",
        "merge_select_models = merge_offline.selection:main",
        "merge_reproduce_paper = merge_offline.paper_tables:main",
        "merge_combined_breakdown = merge_offline.combined_breakdown:main",
        "merge_pareto_st = merge_offline.pareto:main",
        "merge_courtesy_tradeoff = merge_offline.tradeoff:courtesy_main",
        "merge_tradeoff = merge_offline.tradeoff:main",
        "merge_robustness = merge_offline.robustness:main",
        "merge_sense_traffic = merge_offline.sense_traffic:main",
        "merge_plot_st_graph = merge_offline.plot_st_graph:main",
        "merge_bench_st = merge_offline.bench_st:main",
        "merge_bench = merge_offline.bench:main",
        "merge_bench_live_view = merge_offline.bench_live_view:main",
        "merge_golden_trace = merge_offline.golden:main",
        "merge_bench_speed = merge_offline.bench_speed:main",
    ]},
)
