from horizon_bench.benchmark.cli import main

main()
