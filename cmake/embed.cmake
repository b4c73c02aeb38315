# cmake -DIN=file -DOUT=file.cpp -DNAME=symbol -P embed.cmake: writes a C++ source defining
# `extern const char* const NAME` in namespace calfree::engine with the file's text.
file(READ "${IN}" text)
file(WRITE "${OUT}" "namespace calfree::engine {\nextern const char* const ${NAME};\nconst char* const ${NAME} = R\"calfree_embed(${text})calfree_embed\";\n}\n")
