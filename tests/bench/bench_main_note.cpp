// terraind_bench holds every benchmark (DESIGN.md "Benchmarks"); one source file per area:
// bench_decode.cpp (BM_Decode_<Sensor>), bench_mrf.cpp (BM_Mrf_<Variant>/<size>),
// bench_pipeline.cpp (BM_Pipeline_<Input>), bench_plan.cpp (BM_Plan_<Case>).
// main() comes from benchmark::benchmark_main.
