/* placeholder entry point; replaced by the cli module */
int main(void) { return 0; }
