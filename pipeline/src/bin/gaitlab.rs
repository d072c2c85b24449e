fn main() {
    std::process::exit(gaitlab_pipeline::cli::main());
}
